"""The motion planner: MoveJ synchronisation and limits, MoveL line and speed, z5 corners and stop points."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from controller.kinematics import Kinematics
from controller.motion import MotionPlanner, MotionProfile, sample_planner
from controller.rapid import speed, zone
from tests.conftest import scaled

Q_HOME = np.array([-1.0511856959, 0.0372526128, 0.1363677781, 0.0001622365, 1.3960249144, 0.9375421358])


@pytest.fixture(scope="module")
def kin():
    return Kinematics()


def _target(kin, q):
    return kin.forward(q)


def test_movej_axes_start_and_stop_together_within_limits(kin, rng):
    prof = MotionProfile()
    dt = 0.0005
    for _ in range(scaled(12)):
        q0 = rng.uniform(kin.lower * 0.8, kin.upper * 0.8)
        q1 = np.clip(q0 + rng.uniform(-1.0, 1.0, 6), kin.lower * 0.8, kin.upper * 0.8)
        pl = MotionPlanner(kin, q0, 0.0, prof)
        pl.submit("joint", _target(kin, q1), q1, speed("v1000"), zone("fine"), 0.0)
        T = pl.standstill_time()
        S = sample_planner(pl, 0.0, T + 0.01, dt)
        assert np.allclose(S.q[-1], q1, atol=1e-9)
        moving = np.abs(q1 - q0) > 1e-3
        for j in np.nonzero(moving)[0]:
            changed = np.nonzero(np.abs(S.qd[:, j]) > 1e-6)[0]
            assert S.t[changed[0]] < 0.01 and abs(S.t[changed[-1]] - T) < 0.01, "all axes start and arrive together"
        assert np.all(S.q >= kin.lower - 1e-9) and np.all(S.q <= kin.upper + 1e-9)
        assert np.all(np.abs(S.qd) <= kin.max_speed * (1 + 1e-9))
        assert np.all(np.abs(S.qdd) <= np.array(prof.joint_acc) * (1 + 1e-6))
        jerk = np.diff(S.qdd, axis=0) / dt
        assert np.all(np.abs(jerk) <= np.array(prof.joint_jerk) * (1 + 1e-3) + 1e-6)


def test_movej_pace_follows_the_programmed_tcp_speed(kin):
    T0 = kin.forward(Q_HOME)
    T1 = pin.SE3(T0.rotation, np.array(T0.translation) + [0.1, 0.0, 0.0])
    q1 = kin.solve(T1, Q_HOME).q
    pl = MotionPlanner(kin, Q_HOME)
    pl.submit("joint", T1, q1, speed("v100"), zone("fine"), 0.0)
    assert pl.standstill_time() == pytest.approx(1.0, rel=1e-6), "100 mm at v100 takes at least 1 s"


def test_movel_line_and_speed(kin):
    T0 = kin.forward(Q_HOME)
    T1 = pin.SE3(T0.rotation, np.array(T0.translation) + [0.15, 0.10, -0.05])
    q1 = kin.solve(T1, Q_HOME).q
    pl = MotionPlanner(kin, Q_HOME)
    pl.submit("linear", T1, q1, speed("v100"), zone("fine"), 0.0)
    S = sample_planner(pl, 0.0, pl.standstill_time(), 0.001)
    p0, p1 = np.array(T0.translation), np.array(T1.translation)
    u = (p1 - p0) / np.linalg.norm(p1 - p0)
    off_line = np.linalg.norm((S.tcp - p0) - np.outer((S.tcp - p0) @ u, u), axis=1)
    assert off_line.max() < 1e-4, "within 0.1 mm of the line"
    assert np.linalg.norm(S.tcp[-1] - p1) < 1e-8
    v = np.linalg.norm(np.diff(S.tcp, axis=0), axis=1) / 0.001
    cruise = v[len(v) // 3: 2 * len(v) // 3]
    assert np.all(np.abs(cruise - 0.100) < 0.001), "v_tcp within 1 % in the constant-speed phase"


def _corners(kin, spacing_m):
    T0 = kin.forward(Q_HOME)
    p0 = np.array(T0.translation)
    offs = ([spacing_m, 0, 0], [spacing_m, spacing_m, 0], [0, spacing_m, 0], [0, 0, 0])
    return T0, [pin.SE3(T0.rotation, p0 + np.array(o)) for o in offs]


def test_z5_corners_are_cut_without_stopping_when_the_next_move_is_known(kin):
    T0, targets = _corners(kin, 0.03)
    pl = MotionPlanner(kin, Q_HOME)
    t = 0.0
    for T in targets:
        t = pl.submit("joint", T, kin.solve(T, pl.sample(t)[0]).q, speed("v100"), zone("z5"), t)
    S = sample_planner(pl, 0.0, pl.standstill_time() + 0.01, 0.001)
    speed_tcp = np.linalg.norm(np.gradient(S.tcp, S.t, axis=0), axis=1)
    for T in targets[:-1]:
        d = np.linalg.norm(S.tcp - np.array(T.translation), axis=1)
        i = int(d.argmin())
        assert 1e-4 < d[i] < 0.005, "within the zone, not on the point"
        assert speed_tcp[i] > 0.03, "no stop at a fly-by point"
    assert pl.corner_paths == 3 and pl.stop_points == 0
    assert np.linalg.norm(S.tcp[-1] - targets[-1].translation) < 1e-8  # the last point is reached


def test_a_late_next_move_turns_the_fly_by_point_into_a_stop_point(kin):
    T0, targets = _corners(kin, 0.03)
    pl = MotionPlanner(kin, Q_HOME)
    release = pl.submit("joint", targets[0], kin.solve(targets[0], Q_HOME).q, speed("v100"), zone("z5"), 0.0)
    t_zone = pl.segments[-1].t_zone
    assert release == pytest.approx(t_zone - 0.1)  # the program pointer runs 0.1 s ahead of the zone
    late = t_zone + 0.05  # the thesis's case: the next vector comes after the TCP entered the zone
    pl.submit("joint", targets[1], kin.solve(targets[1], pl.sample(late)[0]).q, speed("v100"), zone("z5"), late)
    S = sample_planner(pl, 0.0, pl.standstill_time(), 0.001)
    d = np.linalg.norm(S.tcp - np.array(targets[0].translation), axis=1)
    assert d.min() < 1e-8, "the robot stops on the point"
    i = int(d.argmin())
    assert np.linalg.norm(S.qd[i]) < 1e-9
    assert pl.stop_points == 1 and pl.corner_paths == 0


def test_zones_shrink_to_half_the_distance_between_points(kin):
    T0, targets = _corners(kin, 0.006)  # points 6 mm apart: a 5 mm zone becomes 3 mm
    pl = MotionPlanner(kin, Q_HOME)
    t = 0.0
    for T in targets:
        t = pl.submit("joint", T, kin.solve(T, pl.sample(t)[0]).q, speed("v100"), zone("z5"), t)
    assert all(abs(seg.zone_eff_m - 0.003) < 1e-12 for seg in pl.segments[:-1])
    S = sample_planner(pl, 0.0, pl.standstill_time(), 0.0005)
    for T in targets[:-1]:
        assert np.linalg.norm(S.tcp - np.array(T.translation), axis=1).min() < 0.003


def test_stop_is_smooth(kin):
    T0, targets = _corners(kin, 0.2)
    pl = MotionPlanner(kin, Q_HOME)
    pl.submit("joint", targets[0], kin.solve(targets[0], Q_HOME).q, speed("v1000"), zone("fine"), 0.0)
    t_rest = pl.stop(0.3)
    S = sample_planner(pl, 0.25, t_rest + 0.05, 0.0005)
    assert np.max(np.abs(np.diff(S.q, axis=0))) < 0.01, "no jump"
    assert np.allclose(S.qd[-1], 0.0, atol=1e-9)


def test_the_servos_set_point_is_the_sampled_position_bit_for_bit(kin):
    """`MotionPlanner.position` (the servos' set-point) and `positions` (those of one advance of the world, with
    their shortcut for the newest segment) are ``sample(t)[0]`` exactly: before the first move, along z5 corners
    (the blended segments), on a MoveL, and after the last, including the segments' own start and end instants."""
    T0, targets = _corners(kin, 0.03)
    pl = MotionPlanner(kin, Q_HOME, 0.2)
    ts = list(np.arange(0.0, 0.2, 0.0137))
    t = 0.2
    for k, T in enumerate(targets):
        kind = "linear" if k == 1 else "joint"
        t = pl.submit(kind, T, kin.solve(T, pl.sample(t)[0]).q, speed("v100"), zone("fine" if k <= 1 else "z5"), t)
        ts += list(np.arange(0.2, t, 0.0031)) + [seg.t0 for seg in pl.segments] + [seg.t_end for seg in pl.segments]
        for u in ts:  # while the plan grows: the newest segment changes
            assert np.array_equal(pl.position(u), pl.sample(u)[0]), u
        many = np.empty((len(ts), 6))
        pl.positions(ts, many)  # a world's advance: every step's set-point in one call
        assert np.array_equal(many, np.array([pl.sample(u)[0] for u in ts]))
    end = pl.standstill_time()
    tail = list(np.arange(t, end + 0.5, 0.0029)) + [end]
    for u in tail:
        assert np.array_equal(pl.position(u), pl.sample(u)[0]), u
    many = np.empty((len(tail), 6))
    pl.positions(tail, many)
    assert np.array_equal(many, np.array([pl.sample(u)[0] for u in tail]))
    assert pl.corner_paths >= 1 and any(seg.traj is None for seg in pl.segments)  # a corner and a line were there
