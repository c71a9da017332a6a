"""The world's guards (issue 11): MuJoCo warnings stop a run at their step; the robot comes from one description;
the steps of an advance, taken in one rollout, are one `mj_step` after another."""

from __future__ import annotations

import shutil

import mujoco
import numpy as np
import pytest

from controller.errors import ModelError
from controller.kinematics import Kinematics
from controller.robot import RobotDescription, default_robot
from twin.errors import ConfigError
from twin.station.config import SceneConfig
from twin.station.operator import Operator, OperatorSettings
from twin.world.physics import PhysicsWarning, World
from twin.world.scene import Scene


def test_a_mujoco_warning_stops_the_run_at_its_step_naming_time_and_warning(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT where it runs
    scene = Scene.build(SceneConfig())
    q_home = scene.q_home
    bad_after = 0.02

    def reference(t):
        return q_home if t < bad_after else np.full(6, np.nan)  # a NaN set-point: mjWARN_BADCTRL

    world = World(scene, Operator(OperatorSettings(), 0), reference)
    world.advance_to(bad_after - 0.005)  # clean so far
    with pytest.raises(PhysicsWarning) as info:
        world.advance_to(1.0)
    msg = str(info.value)
    assert "BADCTRL" in msg
    t = float(msg.split("t = ")[1].split(" s")[0])
    assert bad_after <= t < bad_after + 0.01, "stopped at the step, not at the end of the run"
    assert scene.data.time < 0.1


def test_the_shipped_robot_is_described_once_and_matches_its_mjcf():
    r = default_robot()
    assert r.mjcf.name == "irb120.xml" and r.dof == 6 and r.tool_site == "tool0"
    scene = Scene.build(SceneConfig())
    assert scene.robot == r
    assert np.array_equal(scene.q_home, r.home_joints())
    assert Kinematics().robot == r


def test_another_mjcf_is_wired_everywhere_or_refused(tmp_path):
    src = default_robot().mjcf
    lone = tmp_path / "lone" / "robot.xml"
    lone.parent.mkdir()
    shutil.copy(src, lone)
    with pytest.raises(ConfigError, match="no robot.toml beside it"):
        Scene.build(SceneConfig(mjcf=str(lone)))
    with pytest.raises(ModelError, match="no robot.toml beside it"):
        Kinematics(lone)
    # with its description beside it, the scene, the kinematics and the world all use that robot
    d = tmp_path / "described"
    d.mkdir()
    shutil.copy(src, d / "arm.xml")
    toml = (default_robot().mjcf.parent / "robot.toml").read_text()
    (d / "robot.toml").write_text(toml.replace('mjcf = "irb120.xml"', 'mjcf = "arm.xml"').replace('"IRB 120"', '"copy"'))
    cfg = SceneConfig(mjcf=str(d / "arm.xml"))
    scene = Scene.build(cfg)
    assert scene.robot.name == "copy" and scene.robot.mjcf == (d / "arm.xml").resolve()
    assert Kinematics(scene.robot).mjcf == scene.robot.mjcf
    # a description that does not match its MJCF is refused with the reason
    (d / "robot.toml").write_text(toml.replace('mjcf = "irb120.xml"', 'mjcf = "arm.xml"').replace('"joint_6"]', '"joint_9"]'))
    with pytest.raises(ModelError, match="joint_9"):
        Kinematics(RobotDescription.load(d / "robot.toml"))


def test_a_corrupt_robot_description_is_named(tmp_path):
    (tmp_path / "robot.toml").write_text("name = \n")
    with pytest.raises(ModelError, match="robot.toml is not a valid TOML file"):
        RobotDescription.load(tmp_path / "robot.toml")
    (tmp_path / "robot.toml").write_text('name = "x"\nmjcf = "nothere.xml"\njoint_names = ["a"]\nlink_names = ["b"]\n')
    with pytest.raises(ModelError, match="nothere.xml not found"):
        RobotDescription.load(tmp_path / "robot.toml")


def _stepped_alone(scene: Scene, reference, ends) -> list[np.ndarray]:
    """The world as one mj_step after another (the loop the rollout replaced), its state at each end."""
    m, d = scene.model, scene.data
    out = []
    for t in ends:
        while d.time < t - 0.5 * m.opt.timestep:
            d.ctrl[:] = reference(d.time)
            mujoco.mj_step(m, d)
        out.append(np.concatenate([[d.time], d.qpos, d.qvel, d.qacc_warmstart, d.act, d.xpos.ravel()]))
    return out


def test_the_batched_advance_is_one_mj_step_after_another():
    cfg = SceneConfig()
    q0 = Scene.build(cfg).q_home

    def reference(t):  # a moving set-point (the servos lag it: the dynamics matter)
        return q0 + np.array([0.4, -0.3, 0.2, 0.5, -0.4, 0.6]) * np.sin(3.0 * t)

    ends = [0.0005, 0.013, 0.0131, 0.2, 0.2004, 0.37, 0.9]  # inside a step, one step, many steps
    want = _stepped_alone(Scene.build(cfg), reference, ends)
    scene = Scene.build(cfg)
    world = World(scene, Operator(OperatorSettings(), 0), reference)
    d = scene.data
    for t, w in zip(ends, want):
        world.advance_to(t)
        got = np.concatenate([[d.time], d.qpos, d.qvel, d.qacc_warmstart, d.act, d.xpos.ravel()])
        assert np.array_equal(got, w), f"the world at {t} s differs from one mj_step after another"
    assert world.steps == round(0.9 / scene.model.opt.timestep)
