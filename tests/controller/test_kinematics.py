"""IRB 120 kinematics: pinocchio against MuJoCo on the same MJCF, the closed-form inverse, pHome."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from controller.errors import ConfigurationError, JointLimitError, OutsideReachError
from controller.kinematics import Kinematics, default_mjcf_path, quarter_revolutions
from controller.programs.thesis_data import thesis_phome, thesis_wobj_camera
from tests import tolerances as tol
from tests.conftest import scaled

# Reference section 4 (ROS-Industrial irb120_3_58), typed here as the independent oracle.
REFERENCE_LIMITS = [
    (-2.87979, 2.87979),
    (-1.91986, 1.91986),
    (-1.91986, 1.22173),
    (-2.79253, 2.79253),
    (-2.094395, 2.094395),
    (-6.98132, 6.98132),
]
REFERENCE_SPEEDS = [4.36332, 4.36332, 4.36332, 5.58505, 5.58505, 7.33038]
REFERENCE_MASSES = [6.215, 3.067, 3.909, 2.944, 1.328, 0.546, 0.137]


@pytest.fixture(scope="module")
def kin() -> Kinematics:
    return Kinematics()


@pytest.fixture(scope="module")
def mj():
    model = mujoco.MjModel.from_xml_path(str(default_mjcf_path()))
    return model, mujoco.MjData(model)


def test_tool0_at_zero(kin):
    T = kin.forward(np.zeros(6))
    assert np.max(np.abs(np.array(T.translation) - [0.374, 0.0, 0.630])) < tol.FK_POSITION_M
    # tool0's z axis is the flange normal (+x of the base at zero joints)
    assert np.allclose(np.array(T.rotation)[:, 2], [1.0, 0.0, 0.0], atol=1e-12)


def test_mujoco_and_pinocchio_agree(kin, mj, rng):
    model, data = mj
    site = model.site("tool0").id
    worst_p = worst_r = 0.0
    for _ in range(scaled(1000)):
        q = rng.uniform(kin.lower, kin.upper)
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        T = kin.forward(q)
        worst_p = max(worst_p, np.max(np.abs(data.site_xpos[site] - T.translation)))
        R_mj = data.site_xmat[site].reshape(3, 3)
        worst_r = max(worst_r, np.linalg.norm(pin.log3(R_mj.T @ T.rotation)))
    assert worst_p < tol.FK_POSITION_M
    assert worst_r < tol.FK_ROTATION_RAD


def test_jacobian_matches_finite_differences(kin, rng):
    for _ in range(20):
        q = rng.uniform(kin.lower * 0.9, kin.upper * 0.9)
        J = kin.jacobian(q)
        T0 = kin.forward(q)
        h = 1e-7
        for j in range(6):
            dq = np.zeros(6)
            dq[j] = h
            T1 = kin.forward(q + dq)
            v = (np.array(T1.translation) - T0.translation) / h
            w = pin.log3(T0.rotation.T @ T1.rotation)
            w = np.array(T0.rotation) @ w / h
            assert np.allclose(J[:3, j], v, atol=1e-6)
            assert np.allclose(J[3:, j], w, atol=1e-6)


def test_limits_speeds_and_masses_equal_the_reference(kin, mj):
    model, _ = mj
    assert np.allclose(kin.lower, [lo for lo, _ in REFERENCE_LIMITS], atol=0, rtol=0)
    assert np.allclose(kin.upper, [hi for _, hi in REFERENCE_LIMITS], atol=0, rtol=0)
    assert np.array_equal(model.jnt_range, np.array(REFERENCE_LIMITS))
    assert np.array_equal(kin.max_speed, np.array(REFERENCE_SPEEDS))
    assert np.allclose(model.body_mass[1:], REFERENCE_MASSES, atol=1e-12)
    # the servos cannot be commanded outside the joint limits
    assert np.array_equal(model.actuator_ctrlrange, np.array(REFERENCE_LIMITS))


def test_inverse_contains_the_original_and_reproduces_the_pose(kin, rng):
    counts = []
    for _ in range(scaled(1000)):
        q = rng.uniform(kin.lower, kin.upper)
        T = kin.forward(q)
        sols = kin.inverse(T)
        counts.append(len(sols))
        assert min(np.max(np.abs(s.q - q)) for s in sols) < tol.IK_JOINT_RAD
        for s in sols:
            assert kin.within_limits(s.q)
            err = pin.log6(kin.forward(s.q).actInv(T)).vector
            assert np.max(np.abs(err)) < tol.IK_POSE_M
            assert s.conf == kin.confdata(s.q)
    assert max(counts) > 2, "axis 6's +-400 deg range must give repeated solutions somewhere"


def test_selection_rule(kin, rng):
    q = np.array([0.3, 0.2, -0.4, 0.5, 0.8, -0.2])
    T = kin.forward(q)
    sols = kin.inverse(T)
    assert np.allclose(kin.select(sols, q).q, q, atol=tol.IK_JOINT_RAD)
    other = next(s for s in sols if s.conf != kin.confdata(q))
    assert kin.select(sols, q, conf=other.conf).conf == other.conf
    with pytest.raises(ConfigurationError, match="no solution with confdata"):
        kin.select(sols, q, conf=(3, 3, 3, 7))
    # a joint a hair across 0 deg: the adjacent quarter turn is accepted, the exact one preferred
    q0 = np.array([0.3, 0.2, -0.4, -1e-4, 0.8, -0.2])
    near = kin.select(kin.inverse(kin.forward(q0)), q0, conf=(0, 0, -1, kin.confdata(q0)[3]))
    assert np.allclose(near.q, q0, atol=1e-8) and near.conf[1] == -1


def test_unreachable_poses_raise_named_errors(kin):
    far = pin.SE3(np.eye(3), np.array([1.5, 0.0, 0.5]))
    with pytest.raises(OutsideReachError, match="outside the reach"):
        kin.inverse(far)
    # Straight behind the robot at the height of axis 2: reachable only by turning axis 1 by 180 deg,
    # which is outside its +-165 deg.
    behind = kin.forward(np.array([0.0, 0.5, 0.0, 0.0, 0.5, 0.0]))
    R = pin.utils.rotate("z", math.pi)
    T = pin.SE3(R @ behind.rotation, R @ behind.translation)
    with pytest.raises(JointLimitError, match="joint_1"):
        kin.inverse(T)
    assert OutsideReachError.event_code == 50050 and JointLimitError.event_code == 50027


def test_quarter_revolutions():
    assert [quarter_revolutions(math.radians(a)) for a in (0, 45, 90, 135, 359, -1, -89, -91, -181)] == [
        0, 0, 1, 1, 3, -1, -1, -2, -3
    ]


def test_phome_in_the_base_and_its_configuration(kin):
    wobj, p = thesis_wobj_camera(), thesis_phome()
    T = wobj.to_base(p)
    assert np.max(np.abs(np.array(T.translation) * 1000 - [158.75, -277.49, 504.59])) < tol.PHOME_MM
    assert np.array(T.rotation)[2, 2] < -0.9999, "the tool axis points down"
    sol = kin.solve(T, np.zeros(6), conf=p.robconf)
    assert sol.conf[0] == -1 and sol.conf == p.robconf
    wrist_from_axis2 = np.linalg.norm(np.array(T.translation) - [0, 0, kin.d1])
    assert abs(wrist_from_axis2 - 0.385) < 0.001  # reference section 2: 385 mm from the axis-2 joint


def test_keyframe_is_phome(kin, mj):
    model, data = mj
    mujoco.mj_resetDataKeyframe(model, data, model.key("pHome").id)
    mujoco.mj_kinematics(model, data)
    T = thesis_wobj_camera().to_base(thesis_phome())
    assert np.max(np.abs(data.site_xpos[model.site("tool0").id] - T.translation)) < 1e-6
    assert np.array_equal(data.ctrl, data.qpos)


def test_servo_lag_is_a_few_milliseconds(mj):
    model, data = mj
    mujoco.mj_resetDataKeyframe(model, data, model.key("pHome").id)
    q0 = data.qpos.copy()
    speed = 0.5  # rad/s on every axis, away from the limits
    sign = np.array([1, 1, -1, 1, -1, 1])
    for _ in range(400):
        data.ctrl[:] = q0 + sign * speed * data.time
        mujoco.mj_step(model, data)
    lag_s = (data.ctrl - data.qpos) * sign / speed
    assert np.all(lag_s > tol.SERVO_LAG_S[0]) and np.all(lag_s < tol.SERVO_LAG_S[1]), lag_s
    assert [w.number for w in data.warning] == [0] * len(data.warning)
