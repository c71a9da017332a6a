"""Controller room: an IRC5-like motion planner on ruckig — MoveJ, MoveL, fly-by zones, stop points.

The planner is passive and time-explicit: `submit` a move at time t, `sample` the joint reference at any
later time. Both clocks drive it the same way (a SimPy process, or the wall clock).

Semantics (reference section 2):

- **MoveJ**: jerk-limited joint interpolation (ruckig, time-synchronised: all axes start and arrive
  together). The pace is set by the limiting axis under the joint speed limits, and by the programmed
  speed: the move takes at least ``L / v_tcp`` and ``angle / v_ori`` (so the TCP speed is only
  approximately kept, as on the IRC5).
- **MoveL**: the TCP on a straight line in the base (a work object is a fixed frame, so a line in it is a
  line in the base), orientation interpolated by slerp on the same path fraction; a jerk-limited profile
  on the path length (``v_tcp``, TCP acceleration and jerk), inverse kinematics along the path with the
  configuration kept; slowed down until every joint speed is within its limit.
- **Zones**: the corner path begins when the TCP enters the zone (a sphere of ``pzone_tcp`` around the
  programmed point) and blends into the next movement: ruckig re-plans from the state at the zone entry
  (position, velocity, acceleration) toward the next point, so speed and acceleration stay continuous.
  A zone is reduced to half the distance to the previous and to the next programmed point.
- **Program pointer**: a fly-by move releases the program ``dt_lookahead_s`` (0.1 s) before the TCP
  enters the zone; a ``fine`` move releases it at standstill on the point. The next movement must be
  known by the time the TCP enters the zone, else the fly-by point becomes a stop point: the robot
  decelerates and stops on the point (it was planned to rest there) and the next move starts from rest.
- **MoveL corner paths** are not blended here: a MoveL fly-by point is executed as a stop point.
- **Speed override** 0..100 % scales the programmed and the joint speed limits (not accelerations).
- **Stop**: `stop` brings every axis to rest along its current path direction with the jerk and
  acceleration limits — never by a jump.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from ruckig import (
    ControlInterface,
    InputParameter,
    Result,
    Ruckig,
    Synchronization,
    Trajectory,
)

from controller.errors import ControllerError
from controller.kinematics import Kinematics
from controller.rapid import SpeedData, ZoneData

log = logging.getLogger(__name__)


#: A MoveL slower than this many path samples is refused (it runs through a singularity).
MAX_PATH_SAMPLES = 20_000

# Decisions in time and space are taken with a margin, never on the last bits of a float: the zone entry comes
# from forward kinematics and BLAS (whose kernels differ from one x86-64 CPU to another in the last bits), and a
# program polling every 10 ms from a release 0.1 s before the zone lands on the zone entry itself. A move known
# within TIME_EPS_S after the entry still blends; a corner shorter than ZONE_MIN_M is no corner (a zero move, as
# ``Offs(CRobT(), 0, 0, 0)`` sends, is a stop point whatever its last bits say); a start within SPACE_EPS_M of
# the zone is inside it. Each margin is far below what the controller could resolve (1 ns, 1 um, 1 nm) and far
# above the differences between CPUs (1e-15 relative).
TIME_EPS_S = 1e-9
ZONE_MIN_M = 1e-6
SPACE_EPS_M = 1e-9


class MotionError(ControllerError):
    """A move that cannot be planned (ruckig refused it, or it leaves a supervised limit)."""


@dataclass(frozen=True)
class MotionProfile:
    """Accelerations and jerks. Defaults reproduce the datasheet's 0-1 m/s in 0.07 s at the TCP.

    A jerk-limited ramp to v with acceleration a and jerk j takes ``v/a + a/j``: 20 m/s^2 and 1000 m/s^3
    give 0.05 + 0.02 = 0.07 s for 1 m/s. Joint values are the same figures at a 0.5 m lever (axes 1-3)
    and at 0.25 m (axes 4-6) [derived; ABB publishes no joint accelerations].
    """

    joint_acc: tuple[float, ...] = (40.0, 40.0, 40.0, 80.0, 80.0, 80.0)  # rad/s^2
    joint_jerk: tuple[float, ...] = (2000.0, 2000.0, 2000.0, 4000.0, 4000.0, 4000.0)  # rad/s^3
    tcp_acc: float = 20.0  # m/s^2
    tcp_jerk: float = 1000.0  # m/s^3
    dt_lookahead_s: float = 0.1  # reference section 2: about 0.1 s to plan the next move
    path_dt_s: float = 0.002  # MoveL inverse-kinematics sampling
    override: float = 1.0  # 0..1

    def __post_init__(self):
        for name in ("joint_acc", "joint_jerk"):
            v = getattr(self, name)
            if len(v) != 6 or not all(math.isfinite(x) and x > 0 for x in v):
                raise MotionError(f"{name} must be 6 positive numbers, got {v!r}")
        for name in ("tcp_acc", "tcp_jerk", "path_dt_s"):
            if not getattr(self, name) > 0:
                raise MotionError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if not 0.0 <= self.dt_lookahead_s <= 2.0:
            raise MotionError(f"dt_lookahead_s must be in [0, 2] s, got {self.dt_lookahead_s!r}")
        if not 0.0 < self.override <= 1.0:
            raise MotionError(f"override must be in (0, 1] (0 % stops the program, use stop()), got {self.override!r}")


@dataclass
class Segment:
    """One planned movement: a trajectory from ``t0`` to ``t0 + duration`` (or its cut at ``t_cut``)."""

    kind: str  # "joint", "linear" or "stop"
    t0: float
    target: pin.SE3 | None
    q_goal: np.ndarray
    zone_m: float  # programmed zone (m); 0 = fine
    p_start: np.ndarray  # the previous programmed point (m), for zone reduction
    traj: Trajectory | None = None
    path_t: np.ndarray | None = None  # linear: sample times and joints
    path_q: np.ndarray | None = None
    duration: float = 0.0
    zone_eff_m: float = 0.0
    t_zone: float | None = None  # when the TCP enters the zone (None: stop point)
    t_cut: float | None = None  # where the next segment took over
    stop_point: bool = True
    released_at: float = 0.0
    via: np.ndarray | None = None  # MoveC: the circle point (m, base)

    @property
    def t_end(self) -> float:
        return self.t_cut if self.t_cut is not None else self.t0 + self.duration


@dataclass
class Arc:
    """The circle of a MoveC: from the start through the circle point to the end point."""

    center: np.ndarray
    u: np.ndarray  # start - center
    v: np.ndarray  # n x u: the circle's second axis, toward the motion
    angle: float  # rad, start to end

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.u)) * self.angle

    def at(self, f: float) -> np.ndarray:
        a = f * self.angle
        return self.center + math.cos(a) * self.u + math.sin(a) * self.v


def circle_through(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> Arc:
    """The arc from ``a`` through ``b`` to ``c``; MotionError when the three points are (nearly) on a line or
    two of them coincide [doc: MoveC needs three distinct points; the twin's margin is 0.1 mm, assumed]."""
    ab, ac = b - a, c - a
    n = np.cross(ab, ac)
    nn = float(np.linalg.norm(n))
    if min(np.linalg.norm(ab), np.linalg.norm(ac), np.linalg.norm(c - b)) < 1e-4 or nn < 1e-4 * max(
            np.linalg.norm(ab), np.linalg.norm(ac)):
        raise MotionError("MoveC: the start, the circle point and the end point do not define a circle (two are "
                          "the same or the three are on a line)")
    # the center: a + (|ab|^2 (ac x n) + |ac|^2 (n x ab)) / (2 |n|^2)
    center = a + (np.dot(ab, ab) * np.cross(ac, n) + np.dot(ac, ac) * np.cross(n, ab)) / (2.0 * nn * nn)
    nu = n / nn
    u = a - center
    v = np.cross(nu, u)

    def ang(x):
        w = x - center
        return math.atan2(float(np.dot(w, v)), float(np.dot(w, u))) % (2 * math.pi)

    return Arc(center, u, v, ang(c))


class MotionPlanner:
    """Joint reference of the IRB 120 for a stream of RAPID moves (see the module docstring)."""

    def __init__(self, kin: Kinematics, q0: np.ndarray, t0: float = 0.0, profile: MotionProfile | None = None):
        self.kin = kin
        self.profile = profile or MotionProfile()
        self._otg = Ruckig(6)
        self._otg1 = Ruckig(1)
        q0 = np.asarray(q0, dtype=float)
        if not kin.within_limits(q0):
            raise MotionError(f"start joints {q0.tolist()} are outside the joint limits")
        self.segments: list[Segment] = []
        self._rest_q = q0.copy()
        self._rest_t = t0
        self.corner_paths = 0
        self.stop_points = 0

    # ------------------------------------------------------------------ sampling
    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint position, velocity and acceleration references at time t."""
        seg = self.segment_at(t)
        if seg is None:
            z = np.zeros(6)
            return self._rest_q.copy(), z, z.copy()
        return self._eval(seg, min(t, seg.t_end) if seg is not self.segments[-1] else t)

    def position(self, t: float) -> np.ndarray:
        """The joint position reference at time t: ``sample(t)[0]`` without the velocity and acceleration (the
        servos' set-point; a world's advance takes its steps' from `positions`)."""
        seg = self.segment_at(t)
        if seg is None:
            return self._rest_q.copy()
        return self._eval(seg, min(t, seg.t_end) if seg is not self.segments[-1] else t, derivatives=False)

    def positions(self, times, out: np.ndarray) -> None:
        """``out[k] = position(times[k])`` for each time (the servos' set-points of one advance of the world): the
        newest planned segment's in one loop, `_eval`'s operations inline (``tau = min(t - t0, duration)``: the
        servos' time is at or after its start); any other time through `position`."""
        segs = self.segments
        seg = segs[-1] if segs else None
        if seg is None or seg.traj is None:
            for k, t in enumerate(times):
                out[k] = self.position(t)
            return
        t0, duration, at_time = seg.t0, seg.duration, seg.traj.at_time
        for k, t in enumerate(times):
            if t >= t0:
                d = t - t0
                out[k] = at_time(d if d <= duration else duration)[0]
            else:
                out[k] = self.position(t)

    def segment_at(self, t: float) -> Segment | None:
        for seg in reversed(self.segments):
            if t >= seg.t0:
                return seg
        return None

    def _eval(self, seg: Segment, t: float, derivatives: bool = True):
        """(q, qd, qdd) of ``seg`` at time t, or q alone without ``derivatives``."""
        tau = min(max(t - seg.t0, 0.0), seg.duration)
        if seg.traj is not None:
            p, v, a = seg.traj.at_time(tau)
            return (np.array(p), np.array(v), np.array(a)) if derivatives else np.array(p)
        # linear: piecewise-linear joints between IK samples (velocity from the samples' slope)
        ts, qs = seg.path_t, seg.path_q
        i = int(np.clip(np.searchsorted(ts, tau) - 1, 0, len(ts) - 2))
        w = (tau - ts[i]) / (ts[i + 1] - ts[i])
        q = qs[i] + w * (qs[i + 1] - qs[i])
        if not derivatives:
            return q
        v = (qs[i + 1] - qs[i]) / (ts[i + 1] - ts[i]) if tau < seg.duration else np.zeros(6)
        return q, v, np.zeros(6)

    def tcp(self, q: np.ndarray) -> np.ndarray:
        return np.array(self.kin.forward(q).translation)

    def idle(self, t: float) -> bool:
        """True when no movement is under way at t (the robot stands still)."""
        return not self.segments or t >= self.segments[-1].t_end

    def standstill_time(self) -> float:
        return self.segments[-1].t_end if self.segments else self._rest_t

    # ------------------------------------------------------------------ planning
    def submit(self, kind: str, target: pin.SE3, q_goal: np.ndarray, speed: SpeedData, zone: ZoneData,
               t: float, via: np.ndarray | None = None, ready_at=None, duration_s: float | None = None) -> float:
        """Add a MoveJ (``kind="joint"``) or MoveL (``"linear"``) toward ``target``/``q_goal`` at time t.

        ``ready_at()`` (the wall clock's run time, None in simulated time) is read when the path is planned: a
        move from rest starts no earlier, as a controller cannot move the robot along a path it is still
        planning (on a loaded host a MoveC's IK samples take longer than the move itself would). A blended move
        keeps its start in the previous zone. Returns the time at which the program pointer is released (see
        the module docstring).
        """
        if kind not in ("joint", "linear"):
            raise MotionError(f"unknown move kind {kind!r}: joint or linear")
        q_goal = np.asarray(q_goal, dtype=float)
        p_goal = np.array(target.translation)
        prev = self.segments[-1] if self.segments else None
        zone_m = 0.0 if zone.is_fine or kind == "linear" else zone.pzone_tcp / 1000.0
        # where and in which state the new segment starts
        if prev is not None and not prev.stop_point and prev.t_zone is not None and t <= prev.t_zone + TIME_EPS_S:
            # known in time: shrink the previous zone by half the distance to this point, blend at its entry
            prev.zone_eff_m = min(prev.zone_eff_m, 0.5 * float(np.linalg.norm(p_goal - self._point(prev))))
            prev.t_zone = self._zone_entry(prev, prev.zone_eff_m) if prev.zone_eff_m >= ZONE_MIN_M else None
            if prev.t_zone is not None and prev.t_zone + TIME_EPS_S >= t:
                prev.t_zone = max(prev.t_zone, t)  # within the margin: the blend starts now, never before t
                t_start = prev.t_zone
                state = self._eval(prev, t_start)
                prev.t_cut = t_start
                self.corner_paths += 1
                from_rest = False
            else:
                prev.stop_point = True
                self.stop_points += 1
                t_start, state = self._from_rest(prev, t)
                from_rest = True
        else:
            if prev is not None and not prev.stop_point and prev.t_cut is None:
                prev.stop_point = True
                self.stop_points += 1
            t_start, state = self._from_rest(prev, t)
            from_rest = True
        p_start = self._point(prev) if prev is not None else self.tcp(self._rest_q)
        seg = Segment(kind, t_start, target, q_goal, zone_m, p_start, via=via)
        if kind == "joint":
            self._plan_joint(seg, state, speed, p_goal, duration_s)
        else:
            if np.any(np.abs(state[1]) > 1e-9):
                raise MotionError("internal: a MoveL must start from rest")
            self._plan_linear(seg, state[0], speed)
        if from_rest and ready_at is not None:
            seg.t0 = max(seg.t0, ready_at())
        seg.zone_eff_m = min(zone_m, 0.5 * float(np.linalg.norm(p_goal - p_start))) if zone_m > 0 else 0.0
        seg.stop_point = seg.zone_eff_m < ZONE_MIN_M
        seg.t_zone = None if seg.stop_point else self._zone_entry(seg, seg.zone_eff_m)
        if seg.t_zone is None:
            seg.stop_point = True
        self.segments.append(seg)
        if len(self.segments) > 64:
            del self.segments[:-8]
        release = seg.t_end if seg.stop_point else max(t, seg.t_zone - self.profile.dt_lookahead_s)
        seg.released_at = release
        return release

    def _point(self, seg: Segment) -> np.ndarray:
        return np.array(seg.target.translation)

    def _from_rest(self, prev: Segment | None, t: float):
        if prev is None:
            return max(t, self._rest_t), (self._rest_q.copy(), np.zeros(6), np.zeros(6))
        t_start = max(t, prev.t_end)
        q, _, _ = self._eval(prev, prev.t_end)
        return t_start, (q, np.zeros(6), np.zeros(6))

    def _plan_joint(self, seg: Segment, state, speed: SpeedData, p_goal: np.ndarray,
                    duration_s: float | None = None) -> None:
        o = self.profile
        q, v, a = state
        inp = InputParameter(6)
        inp.current_position, inp.current_velocity, inp.current_acceleration = list(q), list(v), list(a)
        inp.target_position = list(seg.q_goal)
        inp.target_velocity = [0.0] * 6
        inp.target_acceleration = [0.0] * 6
        inp.max_velocity = list(self.kin.max_speed * o.override)
        inp.max_acceleration = list(o.joint_acc)
        inp.max_jerk = list(o.joint_jerk)
        inp.min_position = list(self.kin.lower)
        inp.max_position = list(self.kin.upper)
        inp.synchronization = Synchronization.Time
        T_now = self.kin.forward(q)
        dist = float(np.linalg.norm(p_goal - np.array(T_now.translation)))
        angle = float(np.linalg.norm(pin.log3(T_now.rotation.T @ seg.target.rotation)))
        if duration_s is not None:  # the instruction's \T: the move's time, in place of its speed [doc]
            inp.minimum_duration = duration_s / o.override
        else:
            inp.minimum_duration = max(dist / (speed.v_tcp / 1000.0), math.degrees(angle) / speed.v_ori) / o.override
        traj = Trajectory(6)
        try:
            res = self._otg.calculate(inp, traj)
        except ValueError as exc:
            raise MotionError(f"ruckig cannot plan the MoveJ: {exc}") from exc
        if res not in (Result.Working, Result.Finished):
            raise MotionError(f"ruckig cannot plan the MoveJ ({res.name}); target {np.round(seg.q_goal, 4).tolist()}")
        seg.traj = traj
        seg.duration = traj.duration

    def _plan_linear(self, seg: Segment, q0: np.ndarray, speed: SpeedData) -> None:
        o = self.profile
        T0 = self.kin.forward(q0)
        T1 = seg.target
        p0, p1 = np.array(T0.translation), np.array(T1.translation)
        L = float(np.linalg.norm(p1 - p0))
        arc = circle_through(p0, seg.via, p1) if seg.via is not None else None
        if arc is not None:
            L = arc.length
        dR = pin.log3(T0.rotation.T @ T1.rotation)
        angle = float(np.linalg.norm(dR))
        if L < 1e-9 and angle < 1e-9:
            seg.path_t, seg.path_q, seg.duration = np.array([0.0, 1e-3]), np.vstack([q0, q0]), 1e-3
            return
        v_max = speed.v_tcp / 1000.0 * o.override
        for _ in range(6):  # slow down until the joints keep their speed limits
            inp = InputParameter(1)
            inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
            inp.target_position, inp.target_velocity, inp.target_acceleration = [1.0], [0.0], [0.0]
            scale = max(L, 1e-9)  # path fraction f in [0, 1]: limits divided by the length
            inp.max_velocity = [v_max / scale]
            inp.max_acceleration = [o.tcp_acc / scale]
            inp.max_jerk = [o.tcp_jerk / scale]
            inp.minimum_duration = math.degrees(angle) / speed.v_ori / o.override
            traj = Trajectory(1)
            try:
                res = self._otg1.calculate(inp, traj)
            except ValueError as exc:  # ruckig returned an error code its binding does not name
                raise MotionError(f"ruckig cannot plan the MoveL path profile: {exc}") from exc
            if res not in (Result.Working, Result.Finished):
                raise MotionError("ruckig cannot plan the MoveL path profile")
            n = max(2, int(math.ceil(traj.duration / o.path_dt_s)) + 1)
            if n > MAX_PATH_SAMPLES:
                raise MotionError(
                    f"MoveL would take {traj.duration:.1f} s to keep the joint speed limits: the line passes too "
                    "close to a singularity (use MoveJ, or another start pose)")
            ts = np.linspace(0.0, traj.duration, n)
            qs = np.empty((n, 6))
            q_prev = q0
            for i, t in enumerate(ts):
                f = traj.at_time(t)[0][0]
                R = T0.rotation @ pin.exp3(dR * f)
                T = pin.SE3(R, p0 + f * (p1 - p0) if arc is None else arc.at(f))
                q_prev = self.kin.select(self.kin.inverse(T, q_prev), q_prev).q
                qs[i] = q_prev
            qd = np.abs(np.diff(qs, axis=0)) / np.diff(ts)[:, None]
            ratio = float(np.max(qd / (self.kin.max_speed * o.override)))
            if ratio <= 1.0:
                break
            v_max /= ratio * 1.02
        else:
            raise MotionError("MoveL: the line passes too close to a singularity to keep the joint speed limits")
        seg.path_t, seg.path_q, seg.duration = ts, qs, float(traj.duration)
        seg.q_goal = qs[-1].copy()

    def _zone_entry(self, seg: Segment, radius_m: float) -> float | None:
        """First time the TCP is within ``radius_m`` of the segment's target.

        Bisection on the approach with the distance linearised at the goal (``|J_v (q - q_goal)|``, cheap),
        then Newton steps on the exact distance (forward kinematics) to 1 um.
        """
        if radius_m <= 0:
            return None
        p = self._point(seg)
        dist = lambda tau: float(np.linalg.norm(self.tcp(self._eval(seg, seg.t0 + tau)[0]) - p))  # noqa: E731
        if dist(0.0) <= radius_m + SPACE_EPS_M:
            return None  # already inside the zone at the start: no corner to cut
        Jv = self.kin.jacobian(seg.q_goal)[:3]
        lin = lambda tau: float(np.linalg.norm(Jv @ (self._eval(seg, seg.t0 + tau)[0] - seg.q_goal)))  # noqa: E731
        lo, hi = 0.0, seg.duration
        while hi - lo > 2e-4:  # coarse: the Newton steps below finish the job on the exact distance
            mid = 0.5 * (lo + hi)
            if lin(mid) <= radius_m:
                hi = mid
            else:
                lo = mid
        tau = hi
        for _ in range(6):
            q, qd, _ = self._eval(seg, seg.t0 + tau)
            d_vec = self.tcp(q) - p
            d = float(np.linalg.norm(d_vec))
            if abs(d - radius_m) < 1e-6:
                break
            rate = float(d_vec @ (self.kin.jacobian(q)[:3] @ qd)) / max(d, 1e-12)  # d(dist)/dt
            if rate >= -1e-9:
                break
            tau = min(max(tau + (radius_m - d) / rate, 0.0), seg.duration)
        return seg.t0 + tau

    def hold(self, q: np.ndarray, t: float) -> None:
        """Rest at joints q from time t (where an external reference, EGM, left the robot)."""
        q = np.asarray(q, dtype=float).copy()
        if self.segments:
            self.segments[-1].t_cut = min(self.segments[-1].t_end, t)
        self._rest_q, self._rest_t = q, t
        self.segments.append(Segment("stop", t, self.kin.forward(q), q, 0.0, self.tcp(q),
                                     path_t=np.array([0.0, 1e-3]), path_q=np.vstack([q, q]), duration=1e-3))

    def stop(self, t: float) -> float:
        """Bring every axis to rest from its state at t (jerk-limited, never a jump); returns the rest time."""
        q, v, a = self.sample(t)
        if self.segments:
            self.segments[-1].t_cut = min(self.segments[-1].t_end, t)
        if np.all(np.abs(v) < 1e-12) and np.all(np.abs(a) < 1e-12):
            self._rest_q, self._rest_t = q, t
            self.segments.append(Segment("stop", t, self.kin.forward(q), q, 0.0, self.tcp(q),
                                         path_t=np.array([0.0, 1e-3]), path_q=np.vstack([q, q]), duration=1e-3))
            return t
        inp = InputParameter(6)
        inp.control_interface = ControlInterface.Velocity
        inp.current_position, inp.current_velocity, inp.current_acceleration = list(q), list(v), list(a)
        inp.target_velocity = [0.0] * 6
        inp.target_acceleration = [0.0] * 6
        inp.max_velocity = list(self.kin.max_speed)
        inp.max_acceleration = list(self.profile.joint_acc)
        inp.max_jerk = list(self.profile.joint_jerk)
        traj = Trajectory(6)
        if self._otg.calculate(inp, traj) not in (Result.Working, Result.Finished):
            raise MotionError("ruckig cannot plan the stop")
        q_end = np.array(traj.at_time(traj.duration)[0])
        seg = Segment("stop", t, self.kin.forward(q_end), q_end, 0.0, self.tcp(q), traj=traj, duration=traj.duration)
        self.segments.append(seg)
        return seg.t_end


@dataclass
class TrajectorySamples:
    """A sampled reference, for tests and plots: times and joint position, velocity, acceleration."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tcp: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))


def sample_planner(planner: MotionPlanner, t0: float, t1: float, dt: float = 0.001) -> TrajectorySamples:
    ts = np.arange(t0, t1 + 0.5 * dt, dt)
    q, qd, qdd = (np.array(x) for x in zip(*(planner.sample(t) for t in ts)))
    tcp = np.array([planner.tcp(qq) for qq in q])
    return TrajectorySamples(ts, q, qd, qdd, tcp)
