"""Twin room: the closed loop in simulated time — operator, cameras, vision, files, emulated IRC5, MuJoCo.

One SimPy environment drives every actor (DESIGN: "two clocks, one code path"):

- the **producer** (the thesis's MATLAB loop): left image at t, right image at t + 71 ms (each
  acquisition takes 71 ms), the vision pipeline's cost from the timing model, then the file protocol
  (`controller.link.Producer.send_steps`, polling semaphoreB every 0.1 s) in the run directory;
- the **consumer**: the emulated IRC5 running the thesis's RAPID program (`controller.irc5.run_simpy`),
  its joint reference followed by MuJoCo's position servos; `CRobT` reads MuJoCo's joints;
- **MuJoCo** is stepped lazily up to whatever time an actor looks at, with the servo set-point taken from
  the controller at every physics step, so the result does not depend on who looks when;
- a **sampler** records the TCP, the target and the joints at a fixed rate for the metrics.

The run is bit-for-bit repeatable for a seed: every random draw comes from generators seeded by it.
"""

from __future__ import annotations

import logging
import shutil
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import mujoco
import numpy as np
import simpy

from controller.irc5 import IRC5, run_simpy
from controller.programs import thesis_main
from controller.kinematics import Kinematics
from controller.transport.files import LinkNames, Producer, format_frame, read_feedback
from twin.world.cameras import C270Rig
from twin.station.lens import LensModel
from twin.errors import TwinError
from twin.station.operator import Operator
from twin.experiment.scenario import Scenario
from twin.station.config import CAMERA_NAMES
from twin.world.scene import Scene, mujoco_warnings
from vision.pipeline import VisualServoing
from vision.presets import resolve

log = logging.getLogger(__name__)


class World:
    """The MuJoCo side: the robot under its servos, the target, stepped up to a requested time."""

    def __init__(self, scene: Scene, controller: IRC5, operator: Operator):
        self.scene, self.controller, self.operator = scene, controller, operator
        self.model, self.data = scene.model, scene.data
        self.dt = float(self.model.opt.timestep)
        self.tool0 = self.model.site("tool0").id
        self.steps = 0
        self.wall_s = 0.0

    def advance_to(self, t: float) -> None:
        w0 = time.perf_counter()
        d = self.data
        while d.time < t - 0.5 * self.dt:
            d.ctrl[:] = self.controller.q_ref(d.time)
            mujoco.mj_step(self.model, d)
            self.steps += 1
        self.wall_s += time.perf_counter() - w0

    def pose_target(self, t: float) -> np.ndarray:
        p = self.operator.p_m(t)
        self.scene.set_target(p)
        return p

    def joints(self) -> np.ndarray:
        return self.data.qpos[:6].copy()

    def tcp_base(self) -> np.ndarray:
        return self.data.site_xpos[self.tool0].copy()


@dataclass
class RunLog:
    """Everything a run measured, before it is reduced to metrics."""

    t: list = field(default_factory=list)  # sampler times
    tcp_wobj_mm: list = field(default_factory=list)
    target_mm: list = field(default_factory=list)
    q: list = field(default_factory=list)
    qd: list = field(default_factory=list)
    cycles: list = field(default_factory=list)  # one dict per vision cycle
    sent_texts: list = field(default_factory=list)
    wall: dict = field(default_factory=lambda: {"render": 0.0, "vision": 0.0, "protocol": 0.0, "motion": 0.0,
                                               "physics": 0.0, "recording": 0.0, "total": 0.0})


def _rig_for_vision(scenario: Scenario, cams: C270Rig):
    cal = scenario.vision.calibration
    if cal == "truth":
        return cams.true_rig("mm")
    from vision.calibration import load_stereo

    return load_stereo(cal)


def _vision_settings(scenario: Scenario):
    """The preset, with its pixel constants scaled when the images are not the thesis's 1280 x 960.

    The thesis's areas (2000 and 4000 px) and band (4 rows) are defined at 1280 x 960: at another width W
    the areas scale with (W / 1280)^2 and the band with W / 1280, so that a reduced-resolution run makes
    the same decisions as the full one.
    """
    settings = resolve(scenario.vision.preset)  # a name, a preset file or a value (`twin tune`)
    k = scenario.scene.optics.width_px / 1280.0
    if k != 1.0:
        d = settings.detection
        settings = replace(settings, detection=replace(
            d, min_blob_px=int(round(d.min_blob_px * k * k)), min_target_px=int(round(d.min_target_px * k * k)),
            band_rows=max(1, int(round(d.band_rows * k))), roi_margin_px=max(8, int(round(d.roi_margin_px * k)))))
    return settings


def simulate(scenario: Scenario, run_dir: Path, recorder_factory=None, progress=None) -> tuple[RunLog, IRC5, World]:
    """Run a scenario in simulated time with its files in ``run_dir``.

    ``recorder_factory(scene, T_base_wobj, cameras)`` makes a recorder (`twin.record.Recorder`) once the
    world exists; it is closed before this returns. ``progress(t)`` is called with the simulated time.
    """
    run_dir = Path(run_dir)
    handshake = run_dir / "handshake"
    if handshake.exists():
        shutil.rmtree(handshake)
    handshake.mkdir(parents=True)
    w_start = time.perf_counter()
    scene = Scene.build(scenario.scene)
    kin = Kinematics()
    q_home = scene.model.key("pHome").qpos.copy()
    names = LinkNames(buffer=scenario.controller.buffer)
    from controller.motion import MotionProfile

    profile = MotionProfile(dt_lookahead_s=scenario.controller.dt_lookahead_s, override=scenario.controller.override)
    vision_settings = _vision_settings(scenario)
    feedback = scenario.controller.feedback or ("Feedback.txt" if vision_settings.absolute else None)
    irc5 = IRC5(handshake, kin=kin, q0=q_home, names=names, strict=scenario.controller.strict, profile=profile,
                event_file=run_dir / "events.log", feedback=feedback)
    (run_dir / "events.log").write_text("")
    operator = Operator(scenario.operator, scenario.seed)
    world = World(scene, irc5, operator)
    irc5.measure = lambda: (world.advance_to(irc5.now), world.joints())[1]
    irc5.bootstrap()
    rng = np.random.default_rng(scenario.seed)
    lenses = {n: LensModel.webcam(n) if scenario.cameras.lens == "webcam" else LensModel.ideal() for n in CAMERA_NAMES}
    cams = C270Rig(scene, lenses=lenses, settings=scenario.cameras.capture, renderer=scenario.cameras.renderer, rng=rng)
    vs = VisualServoing(_rig_for_vision(scenario, cams), vision_settings)
    home_mm = np.array(irc5.wobj.from_base(kin.forward(q_home)).trans)
    sent_vectors: list[np.ndarray] = []

    def robot_expected() -> np.ndarray | None:
        """Absolute mode: the last reported position plus the vectors sent since that frame."""
        if not vision_settings.absolute:
            return None
        fb = read_feedback(handshake / feedback)
        if fb is None:
            return home_mm + (np.sum(sent_vectors, axis=0) if sent_vectors else 0.0)
        p, n = fb
        later = sent_vectors[n - 1:]
        return np.array(p) + (np.sum(later, axis=0) if later else 0.0)
    producer = Producer(handshake, names=names, poll_s=scenario.timing.producer_poll_s, timeout_s=None)
    wobj = irc5.wobj.T_base_obj
    recorder = recorder_factory(scene, wobj, cams) if recorder_factory is not None else None
    log_ = RunLog()
    env = simpy.Environment()
    acq = scenario.cameras.capture.skew_s
    wall = log_.wall

    def vision_process(env):
        k = 0
        while True:
            t0 = env.now
            world.advance_to(t0)
            p_left = world.pose_target(t0)
            w1 = time.perf_counter()
            left = cams.image(CAMERA_NAMES[0], t0)
            w2 = time.perf_counter()
            wall["render"] += w2 - w1
            yield env.timeout(acq)
            t1 = env.now
            world.advance_to(t1)
            world.pose_target(t1)
            w3 = time.perf_counter()
            right = cams.image(CAMERA_NAMES[1], t1)
            w4 = time.perf_counter()
            wall["render"] += w4 - w3
            yield env.timeout(acq)
            w5 = time.perf_counter()
            decision = vs.step(left, right, robot_expected(), t0)
            w6 = time.perf_counter()
            wall["vision"] += w6 - w5
            yield env.timeout(scenario.timing.processing_s)
            cycle = {"k": k, "t_left": t0, "t_right": t1, "state": decision.state.value,
                     "true_mm": (p_left * 1000.0).tolist(),
                     "raw_mm": None if decision.raw_mm is None else decision.raw_mm.tolist(),
                     "sent": None if decision.send is None else [float(v) for v in decision.send],
                     "step_limited": decision.step_scaled,
                     "xL": decision.detection.xL, "xR": decision.detection.xR,
                     "blobs": len(decision.detection.left_blobs)}
            if recorder is not None:
                wr = time.perf_counter()
                recorder.frame(t0, left, right, decision, cycle)
                wall["recording"] += time.perf_counter() - wr
            if decision.send is not None:
                w7 = time.perf_counter()
                text = format_frame(decision.send)
                for pause in producer.send_steps(decision.send):
                    wall["protocol"] += time.perf_counter() - w7
                    yield env.timeout(pause)
                    w7 = time.perf_counter()
                wall["protocol"] += time.perf_counter() - w7
                log_.sent_texts.append(text)
                sent_vectors.append(np.array(decision.send, dtype=float))
                cycle["t_sent"] = env.now
            log_.cycles.append(cycle)
            k += 1

    def sampler(env):
        period = 1.0 / scenario.timing.metrics_hz
        while True:
            world.advance_to(env.now)
            tcp = world.tcp_base()
            log_.t.append(env.now)
            log_.tcp_wobj_mm.append((np.asarray(wobj.actInv(tcp)) * 1000.0).tolist())
            log_.target_mm.append(operator.p_mm(env.now).tolist())
            log_.q.append(world.joints().tolist())
            log_.qd.append(world.data.qvel[:6].tolist())
            if recorder is not None:
                wr = time.perf_counter()
                recorder.sample(env.now, world, log_)
                wall["recording"] += time.perf_counter() - wr
            if progress is not None:
                progress(env.now)
            yield env.timeout(period)

    env.process(run_simpy(env, irc5, thesis_main(irc5)))
    env.process(vision_process(env))
    env.process(sampler(env))
    w_motion0 = time.perf_counter()
    env.run(until=scenario.duration_s)
    world.advance_to(scenario.duration_s)
    wall["total"] = time.perf_counter() - w_start
    wall["physics"] = world.wall_s
    accounted = sum(v for k, v in wall.items() if k not in ("total", "motion"))
    wall["motion"] = max(0.0, (time.perf_counter() - w_motion0) - accounted)  # controller + SimPy + sampling
    if recorder is not None:
        recorder.close()
    cams.close()
    warnings = mujoco_warnings(world.data)
    if warnings:
        raise TwinError(f"MuJoCo warnings during the run: {warnings}")
    return log_, irc5, world




def run(scenario: Scenario, out: Path, record: bool = True, make_plots: bool = True, progress: bool = False) -> dict:
    """Simulate a scenario and write ``metrics.json``, ``timing.json``, ``events.log``, ``samples.csv``,
    ``run.rrd`` and ``plots/*.png`` into ``out``; returns the metrics (with the timing under "timing")."""
    import json

    from tqdm import tqdm

    from twin.experiment.metrics import compute
    from twin.experiment.record import Recorder, plots

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    bar = tqdm(total=round(scenario.duration_s, 2), unit="sim s", disable=not progress, leave=False,
               bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]")
    last = [0.0]

    def tick(t):
        if t - last[0] >= 0.2:
            bar.update(round(t - last[0], 3))
            last[0] = t

    factory = (lambda scene, wobj_T, cams: Recorder(out / "run.rrd", scenario, scene, wobj_T, cams)) if record else None
    try:
        log_, irc5, world = simulate(scenario, out, recorder_factory=factory, progress=tick if progress else None)
    finally:
        bar.close()
    pending = (out / "handshake" / irc5.names.semaphore_a).exists()
    metrics = compute(log_, irc5, scenario, pending)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True))
    # wall-clock figures vary from run to run: they go beside metrics.json, which is repeatable
    timing = {"wall_s": {k: round(v, 4) for k, v in log_.wall.items()},
              "real_time_factor": round(scenario.duration_s / max(log_.wall["total"], 1e-9), 4),
              "physics_steps": world.steps}
    (out / "timing.json").write_text(json.dumps(timing, indent=2, sort_keys=True))
    metrics = {**metrics, "timing": timing}
    with open(out / "samples.csv", "w") as fh:
        fh.write("t_s,tcp_x_mm,tcp_y_mm,tcp_z_mm,target_x_mm,target_y_mm,target_z_mm\n")
        for t, a, b in zip(log_.t, log_.tcp_wobj_mm, log_.target_mm):
            fh.write(f"{t:.4f},{a[0]:.4f},{a[1]:.4f},{a[2]:.4f},{b[0]:.4f},{b[1]:.4f},{b[2]:.4f}\n")
    if make_plots:
        plots(out / "plots", log_, metrics)
    return metrics

