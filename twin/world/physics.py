"""Twin room (world): MuJoCo's physics under the controller's servo reference, stepped up to a requested
time, with a per-step guard on MuJoCo's warnings.

`World` is stepped lazily: whatever actor looks at time t (the controller's ``CRobT``, a camera, the
sampler) first advances it to t, with the servo set-point taken from the reference at every physics step,
so the result does not depend on who looks when. A MuJoCo warning stops the run at the step it occurs
(`PhysicsWarning` names the simulated time and the warning), not at the end of the run.
"""

from __future__ import annotations

import time
from typing import Callable

import mujoco
import numpy as np

from twin.errors import TwinError
from twin.station.operator import Operator
from twin.world.scene import Scene, mujoco_warnings


class PhysicsWarning(TwinError):
    """MuJoCo raised a warning (instability, contact buffer full, ...): the run stops where it happened."""


class World:
    """The MuJoCo side: the robot under its servos, the target, stepped up to a requested time.

    ``reference(t)`` is the joint set-point at time t (the controller's `q_ref`).
    """

    def __init__(self, scene: Scene, operator: Operator, reference: Callable[[float], np.ndarray] | None = None):
        self.scene, self.operator = scene, operator
        self.model, self.data = scene.model, scene.data
        self.robot = scene.robot
        self.dt = float(self.model.opt.timestep)
        self.tool0 = self.model.site(self.robot.tool_site).id
        self.qpos_adr = np.array([self.model.joint(n).qposadr[0] for n in self.robot.joint_names])
        self.qvel_adr = np.array([self.model.joint(n).dofadr[0] for n in self.robot.joint_names])
        self.reference = reference
        self.steps = 0
        self.wall_s = 0.0

    def advance_to(self, t: float) -> None:
        w0 = time.perf_counter()
        m, d = self.model, self.data
        ctrl, warnings, reference, step = d.ctrl, d.warning.number, self.reference, mujoco.mj_step  # views, looked up once
        end = t - 0.5 * self.dt
        while d.time < end:
            ctrl[:] = reference(d.time)
            step(m, d)
            self.steps += 1
            if np.count_nonzero(warnings):  # (a third of ndarray.any's cost on MuJoCo's 8 counters)
                raise PhysicsWarning(f"MuJoCo warning at t = {d.time:.4f} s (step {self.steps}): "
                                     f"{mujoco_warnings(d)}; the run is stopped there")
        self.wall_s += time.perf_counter() - w0

    def measure(self, t: float) -> np.ndarray:
        """The measured joints at time t (what the controller's servo I/O reads)."""
        self.advance_to(t)
        return self.joints()

    def pose_target(self, t: float) -> np.ndarray:
        p = self.operator.p_m(t)
        cfg = self.scene.cfg
        if cfg.target == "tag":
            R = self.operator.R(t)
            self.scene.set_target_pose(p, R.as_matrix())
            if cfg.occluder:
                from twin.station.orientation import occluder_pose

                self.scene.set_occluder(*(occluder_pose(R, p, cfg.tag.size_mm) if self.operator.occluded(t) else (None,)))
        else:
            self.scene.set_target(p)
        return p

    def joints(self) -> np.ndarray:
        return self.data.qpos[self.qpos_adr].copy()

    def joint_speeds(self) -> np.ndarray:
        return self.data.qvel[self.qvel_adr].copy()

    def tcp_base(self) -> np.ndarray:
        return self.data.site_xpos[self.tool0].copy()

    def tcp_rotation_base(self) -> np.ndarray:
        """tool0's rotation in the base (world) frame, 3 x 3."""
        return self.data.site_xmat[self.tool0].reshape(3, 3).copy()
