"""Twin room (world): MuJoCo's physics under the controller's servo reference, stepped up to a requested
time, with a per-step guard on MuJoCo's warnings.

`World` is stepped lazily: whatever actor looks at time t (the controller's ``CRobT``, a camera, the
sampler) first advances it to t, with the servo set-point taken from the reference at every physics step,
so the result does not depend on who looks when. A MuJoCo warning stops the run at the step it occurs
(`PhysicsWarning` names the simulated time and the warning), not at the end of the run.

The steps up to t are taken in one call of MuJoCo's rollout (`mujoco.rollout.Rollout`), with the set-points of
every step computed first: the reference is a function of time that nothing changes while the world advances,
so the set-points, and the steps, are those of one `mj_step` after another (the same state bit for bit,
``tests/twin/test_world.py``), and the interpreter's lock is released once per advance instead of once per
step (a rig rendering on its own thread, `twin.world.worker`, runs meanwhile). Where a warning appears, the
advance is taken again step by step from its start to name the step.
"""

from __future__ import annotations

import time
from typing import Callable

import mujoco
import numpy as np
from mujoco import rollout

from twin.errors import TwinError
from twin.station.operator import Operator
from twin.world.scene import Scene, mujoco_warnings


class PhysicsWarning(TwinError):
    """MuJoCo raised a warning (instability, contact buffer full, ...): the run stops where it happened."""


class World:
    """The MuJoCo side: the robot under its servos, the target, stepped up to a requested time.

    ``reference(t)`` is the joint set-point at time t (the controller's `q_ref`); ``references(times, out)``, when
    given, writes ``reference(times[k])`` into ``out[k]`` for a whole advance in one call (the controller's
    `q_refs`).
    """

    def __init__(self, scene: Scene, operator: Operator, reference: Callable[[float], np.ndarray] | None = None,
                 references: Callable | None = None):
        self.scene, self.operator = scene, operator
        self.model, self.data = scene.model, scene.data
        self.robot = scene.robot
        self.dt = float(self.model.opt.timestep)
        self.tool0 = self.model.site(self.robot.tool_site).id
        self.qpos_adr = np.array([self.model.joint(n).qposadr[0] for n in self.robot.joint_names])
        self.qvel_adr = np.array([self.model.joint(n).dofadr[0] for n in self.robot.joint_names])
        self.reference, self.references = reference, references
        self.steps = 0
        self.wall_s = 0.0
        self._spec = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
        self._ctrl_spec = mujoco.mjtState.mjSTATE_CTRL.value
        self._state0 = np.empty((1, mujoco.mj_stateSize(self.model, self._spec)))
        self._warm0 = np.empty((1, self.model.nv))
        self._warnings = self.data.warning.number  # a view of MuJoCo's counters
        self._rollout = rollout.Rollout(nthread=0)

    def advance_to(self, t: float) -> None:
        w0 = time.perf_counter()
        d = self.data
        end = t - 0.5 * self.dt
        if d.time < end:
            self._advance(end)
        self.wall_s += time.perf_counter() - w0

    def _advance(self, end: float) -> None:
        m, d, dt, reference = self.model, self.data, self.dt, self.reference
        times = []
        tk = d.time
        while tk < end:  # the times the steps start at: MuJoCo adds the time step to the time at each step
            times.append(tk)
            tk += dt
        n = len(times)
        ctrl = np.empty((1, n, m.nu))
        if self.references is not None:
            self.references(times, ctrl[0])
        else:
            for k, tk in enumerate(times):
                ctrl[0, k] = reference(tk)
        state0, warm0 = self._state0, self._warm0
        mujoco.mj_getState(m, d, state0[0], self._spec)
        warm0[0] = d.qacc_warmstart
        self._rollout.rollout([m], [d], state0, ctrl, control_spec=self._ctrl_spec, skip_checks=True, nstep=n,
                              initial_warmstart=warm0)
        self.steps += n
        if np.count_nonzero(self._warnings):  # (a third of ndarray.any's cost on MuJoCo's 8 counters)
            self._replay(state0, warm0, ctrl, n)

    def _replay(self, state0, warm0, ctrl, n) -> None:
        """The advance that raised a warning, again one step at a time from its start: the step it appeared at."""
        m, d = self.model, self.data
        self.steps -= n
        mujoco.mj_setState(m, d, state0[0], self._spec)
        d.qacc_warmstart[:] = warm0[0]
        self._warnings[:] = 0  # (they were 0 before this advance: the last one would have raised)
        for k in range(n):
            d.ctrl[:] = ctrl[0, k]
            mujoco.mj_step(m, d)
            self.steps += 1
            if np.count_nonzero(self._warnings):
                raise PhysicsWarning(f"MuJoCo warning at t = {d.time:.4f} s (step {self.steps}): "
                                     f"{mujoco_warnings(d)}; the run is stopped there")
        raise PhysicsWarning(f"MuJoCo warning at t = {d.time:.4f} s (step {self.steps}): {mujoco_warnings(d)}; "
                             "the run is stopped there")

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
