"""Twin room (experiment): the closed loop in simulated time — operator, cameras, vision, files, emulated IRC5,
MuJoCo.

One SimPy environment drives every actor (DESIGN: "two clocks, one code path"):

- the **producer**: `vision.producer.ProducerActor` (the one producer actor, the same as `twin producer`'s)
  over the rendered C270 rig (`twin.world.cameras.RigCapture`), sending through the thesis's files
  (`controller.transport.files.Producer`, polling semaphoreB every 0.1 s) in the run directory;
- the **consumer**: the emulated IRC5 running the scenario's RAPID program (the thesis's, faithful or strict)
  on the program's side of the same files (`controller.irc5.RapidFileSource`); its joint reference is
  followed by MuJoCo's position servos and its ``CRobT`` reads MuJoCo's joints (`twin.world.physics.World`);
- a **sampler** records the TCP, the target and the joints at a fixed rate for the metrics.

The run is bit-for-bit repeatable for a seed: every random draw comes from generators seeded by it.
"""

from __future__ import annotations

import logging
import shutil
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import simpy
from scipy.spatial.transform import Rotation

from controller.irc5 import IRC5, run_simpy
from controller.kinematics import Kinematics
from controller.motion import MotionProfile
from controller.programs import check_link
from controller.programs import program as builtin_program
from controller.transport.files import CONSUMER_LOCK, LinkNames
from controller.transport.registry import TRANSPORTS
from twin.errors import ConfigError, TwinError
from twin.experiment.scenario import Scenario
from twin.experiment.record import regular_or_absent
from twin.station.config import CAMERA_NAMES
from twin.station.lens import LensModel
from twin.station.operator import Operator
from twin.station.truth import sphere_image_centroid
from twin.world.cameras import C270Rig, RigCapture
from twin.world.physics import World
from twin.world.scene import Scene
from vision.pipeline import VisualServoing
from vision.presets import at_width, resolve
from vision.producer import Cycle, ProducerActor, ProducerTiming
from vision.triangulate import triangulate

log = logging.getLogger(__name__)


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
    received_texts: list = field(default_factory=list)  # what the controller's program read, in order
    pending: bool = False  # a frame written and not taken when the run ended
    capture: dict = field(default_factory=dict)  # the render mode and, for region, its frame counts
    latency: list = field(default_factory=list)  # the controller's stamps of each frame (IRC5.latency)
    latency_rows: list = field(default_factory=list)  # each frame's stages, made from them once the run is over
    # the pose target (issue 26): the TCP's and the target's orientations at the sampler's times, unit quaternions
    # (w, x, y, z) in Wobj_camera / the left-camera frame (empty for the ball)
    tcp_q: list = field(default_factory=list)
    target_q: list = field(default_factory=list)
    # the stages' wall seconds: "measurement" is the truth beside the run (the error split, the samples), "motion"
    # the rest of the loop (the controller, the planner, SimPy)
    wall: dict = field(default_factory=lambda: {"render": 0.0, "vision": 0.0, "protocol": 0.0, "motion": 0.0,
                                               "physics": 0.0, "measurement": 0.0, "recording": 0.0, "total": 0.0})


def _rig_for_vision(scenario: Scenario, cams: C270Rig):
    """The rig the vision program uses: "rendered" (the default: the station calibrated as the thesis did it,
    cached), "truth" (the cameras' true parameters: the ideal) or a calibration file."""
    cal = scenario.vision.calibration
    if cal == "truth":
        return cams.true_rig("mm")
    if cal == "rendered":
        from twin.studies.calibration import station_calibration

        return station_calibration(scenario.scene, scenario.cameras.lens, scenario.cameras.capture)[0]
    from vision.calibration import load_stereo

    return load_stereo(cal)


def pose_terms(m, R_true) -> dict:
    """A pose target's cycle for the metrics and the recording: its state, the pair's and the filter's rotation
    against the truth (geodesic, deg), the corners (px) and the quaternions (w, x, y, z)."""
    out = {"pose_state": m.pose.state, "rotation_state": m.rotation_state, "cameras": m.pose.cameras,
           "true_q": R_true.as_quat(scalar_first=True).tolist(),
           "corners": [None if c is None else np.asarray(c).tolist() for c in m.corners]}
    if m.pose.R is not None:
        R_pair = Rotation.from_matrix(m.pose.R)
        out["pose_q"] = R_pair.as_quat(scalar_first=True).tolist()
        out["pose_err_deg"] = float(np.degrees((R_pair * R_true.inv()).magnitude()))
    if m.q_filtered is not None:
        R_f = Rotation.from_quat(m.q_filtered, scalar_first=True)
        out["filtered_q"] = [float(v) for v in m.q_filtered]
        if m.pose.R is not None:  # the filter's error where the tag was seen (while lost it holds on purpose)
            out["filtered_err_deg"] = float(np.degrees((R_f * R_true.inv()).magnitude()))
    return out


def _vision_settings(scenario: Scenario):
    """The scenario's preset at its image width (`vision.presets.at_width`); for the pose target, told the tag the
    scene's plate carries (family, id, size: what a user gives as --tag-*), its corner refinement the preset's.
    A pose preset without a tag in the scene, or a tag with the ball's preset, is a `ConfigError`."""
    from dataclasses import replace

    settings = at_width(resolve(scenario.vision.preset), scenario.scene.optics.width_px)
    tag = scenario.scene.tag
    if scenario.scene.target == "tag":
        if settings.pose is None:
            raise ConfigError("the scene's target is a tag but the vision preset looks for the white ball: choose a "
                              "pose preset (vision.preset = \"thesis-pose\", or a preset file with [pose])")
        marker = tag.spec(settings.pose.marker.refine)
        if marker != settings.pose.marker:
            settings = replace(settings, pose=replace(settings.pose, marker=marker))
    elif settings.pose is not None:
        raise ConfigError("the vision preset looks for a tag but the scene's target is the ball: set [scene] target = "
                          "\"tag\", or choose a ball preset (thesis, subpixel, kalman, ...)")
    return settings


class ErrorSplit:
    """The triangulation error of a cycle in four parts that add up to it (mm, left-camera frame):

    - calibration: the vision's rig against the true rig, for the pixels the vision triangulated;
    - centroids: those pixels against the exact centroids of the sphere's images (detection, rounding, the
      thesis's 1-based pixels, noise), both through the true rig;
    - capture skew: the exact centroids, the right one 71 ms later, against the target where it was when the
      left image was taken, in the real left camera's frame;
    - mounting: that point in the real left camera's frame against the station's (the drawn left camera,
      ``Wobj_camera``), which no calibration of the pair can see.
    """

    def __init__(self, true_rig, left_cam, right_cam, target_diameter_mm: float, method: str, iterations: int,
                 T_drawnL_camL=None):
        self.rig, self.left, self.right = true_rig, left_cam, right_cam
        self.radius_m = target_diameter_mm / 2000.0
        self.method, self.iterations = method, iterations
        self.mount = None if T_drawnL_camL is None or T_drawnL_camL.isIdentity() else T_drawnL_camL.inverse()

    def _real(self, p_m) -> np.ndarray:
        """A point of the station's frame in the real left camera's frame (m)."""
        p = np.asarray(p_m, dtype=float)
        return p if self.mount is None else np.asarray(self.mount.act(p))

    def terms(self, raw_mm, pixels, p_left_m, p_right_m) -> dict:
        xL, xR = (np.array(v, dtype=float).reshape(2, 1) for v in pixels)
        true_pixels = triangulate(self.rig, xL, xR, self.method, self.iterations)[:, 0]
        pL_real = self._real(p_left_m)
        pR = self.rig.to_right(self._real(p_right_m) * 1000.0)  # mm, right camera
        eL = sphere_image_centroid(self.left, pL_real, self.radius_m).reshape(2, 1)
        eR = sphere_image_centroid(self.right, pR / 1000.0, self.radius_m).reshape(2, 1)
        exact = triangulate(self.rig, eL, eR, self.method, self.iterations)[:, 0]
        real, true = pL_real * 1000.0, np.asarray(p_left_m) * 1000.0
        return {"err_calibration_mm": (np.asarray(raw_mm) - true_pixels).tolist(),
                "err_centroid_mm": (true_pixels - exact).tolist(), "err_skew_mm": (exact - real).tolist(),
                "err_mounting_mm": (real - true).tolist(),
                # the centroids' part in pixels (u, v left; u, v right): what the geometry study's sigma_px models
                "err_centroid_px": np.concatenate([(xL - eL)[:, 0], (xR - eR)[:, 0]]).tolist()}


def program_name(scenario: Scenario) -> str:
    """The controller's program: the scenario's, or its transport's default (for the pose target when the
    preset has one; strict when the scenario says so)."""
    if scenario.controller.program:
        return scenario.controller.program
    pose = _vision_settings(scenario).pose is not None  # the frames carry the rotation: a program that applies it
    return TRANSPORTS[scenario.controller.transport].default_program(pose=pose, strict=scenario.controller.strict)


def scenario_transport(directory: Path, names: LinkNames, feedback: str | None, scenario: Scenario):
    """The scenario's transport (`controller.transport.registry`): the producer's sink and the program's link in
    ``directory``, in simulated time."""
    return TRANSPORTS[scenario.controller.transport].simulated(
        directory, names, feedback, producer_poll_s=scenario.timing.producer_poll_s,
        consumer_poll_s=scenario.timing.consumer_poll_s, digits=_vision_settings(scenario).frame_digits)


#: The file a run leaves in its handshake folder, so that a later run into the same --out may remove it.
HANDSHAKE_MARK = ".twin-handshake"


def fresh_handshake(run_dir: Path, names: LinkNames, extra: tuple = ()) -> Path:
    """An empty ``run_dir/handshake``: one a previous run made is removed; a folder holding anything a run
    does not write there is refused (`TwinError`), so a user's files are never deleted."""
    handshake = Path(run_dir) / "handshake"
    if handshake.is_symlink() or (handshake.exists() and not handshake.is_dir()):
        raise TwinError(f"{handshake} is not a folder a run made (a link or a file): remove it or choose another --out")
    if handshake.is_dir():
        ours = {HANDSHAKE_MARK, CONSUMER_LOCK, names.semaphore_a, names.semaphore_b, names.buffer, names.copy, "Feedback.txt", *extra}
        foreign = sorted(e.name for e in handshake.iterdir()
                         if e.name not in ours and not (e.name.startswith(".") and e.name.endswith((".tmp", ".journal"))))
        if foreign or any(e.is_dir() and not e.is_symlink() for e in handshake.iterdir()):
            raise TwinError(f"{handshake} holds files a run does not write ({', '.join(foreign[:5]) or 'a folder'}): "
                            "it is not removed; move them or choose another --out")
        shutil.rmtree(handshake)
    handshake.mkdir(parents=True)
    (handshake / HANDSHAKE_MARK).write_text("made by twin run; a later run into the same folder replaces it\n")
    return handshake


class Stages:
    """The wall-clock seconds of a run's stages (`RunLog.wall`), each timed by one context manager:
    ``with stages.timed("recording"): ...`` adds the block's time to its stage."""

    def __init__(self, wall: dict):
        self.wall = wall

    @contextmanager
    def timed(self, stage: str):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.wall[stage] = self.wall.get(stage, 0.0) + time.perf_counter() - t0


@dataclass
class Bench:
    """The parts of one closed-loop run, built before it runs (`build`): the world (scene, operator, MuJoCo), the
    controller (kinematics, the emulated IRC5 and its program), the transport's two ends, the cameras and the
    vision, and what the measurement needs (the error split, the work object, the home position). `run_bench` then
    wires them to one SimPy clock and runs them. (Named a bench, not a station: in this project the station is the
    camera arc.)"""

    scenario: Scenario
    name: str  # the controller's program
    make_program: object
    scene: Scene
    kin: Kinematics
    irc5: IRC5
    sink: object  # the producer's end of the transport (`controller.transport.base.FrameSink`)
    link: object  # the program's end (`controller.transport.base.ProgramLink`)
    operator: Operator
    world: World
    cams: C270Rig
    capture: RigCapture
    vision: VisualServoing
    split: ErrorSplit
    home_mm: np.ndarray
    wobj: object  # Wobj_camera in the robot's base (pinocchio SE3)
    timing: ProducerTiming
    log: RunLog
    started: float  # perf_counter when the build began
    owns_cams: bool = True  # False: the rig is a kept station's (`twin.world.kept`), not closed after the run


def build(scenario: Scenario, run_dir: Path, transport=None, kept=None, background: bool | None = False) -> Bench:
    """Every part of a run of ``scenario`` in ``run_dir``, made and connected, in the order the run's random draws
    expect (a bench built twice from one scenario runs the same run). ``kept``: a `twin.world.kept.KeptStations`
    whose scene and rig of this station the run takes, reset, instead of new ones (the same run, bit for bit).
    ``background``: the rig renders, and the vision decides, on a thread of the rig's own while the simulation
    steps on (`twin.world.worker`; the same run, bit for bit); None: where the frames are rendered by region
    (a full frame's render is the rasteriser's work on both cores, which the simulation's thread would slow: on
    2 cores the full mode ran no faster with the thread, the region mode 1.1-1.2x faster)."""
    if background is None:
        background = scenario.cameras.render == "region"
    transport = transport or scenario_transport
    run_dir = Path(run_dir)
    names = LinkNames(buffer=scenario.controller.buffer)
    name = program_name(scenario)
    make_program = builtin_program(name)
    if TRANSPORTS[scenario.controller.transport].feedback:  # the files: a module that would ignore the buffer's
        check_link(make_program, names, scenario.controller.feedback)  # name or the feedback's, before any work
    handshake = fresh_handshake(run_dir, names, (scenario.controller.feedback,) if scenario.controller.feedback else ())
    started = time.perf_counter()
    scene = Scene.build(scenario.scene) if kept is None else kept.scene(scenario.scene)
    kin = Kinematics(scene.robot)
    q_home = scene.q_home
    profile = MotionProfile(dt_lookahead_s=scenario.controller.dt_lookahead_s, override=scenario.controller.override)
    vision_settings = _vision_settings(scenario)
    feedback = scenario.controller.feedback or ("Feedback.txt" if vision_settings.absolute else None)
    events = regular_or_absent(run_dir / "events.log", "remove it or choose another --out")
    events.unlink(missing_ok=True)
    irc5 = IRC5(kin=kin, q0=q_home, profile=profile, event_file=run_dir / "events.log")
    sink, link = transport(handshake, names, feedback, scenario)
    operator = Operator(scenario.operator, scenario.seed)
    world = World(scene, operator, reference=irc5.q_ref, references=irc5.q_refs)
    irc5.connect_servo(world.measure)
    link.bootstrap()
    rng = np.random.default_rng(scenario.seed)
    lenses = {n: LensModel.webcam(n) if scenario.cameras.lens == "webcam" else LensModel.ideal() for n in CAMERA_NAMES}
    if kept is None:
        cams = C270Rig(scene, lenses=lenses, settings=scenario.cameras.capture, renderer=scenario.cameras.renderer,
                       rng=rng, render=scenario.cameras.render, background=background)
    else:
        cams = kept.rig(scene, lenses, scenario.cameras.capture, scenario.cameras.renderer, rng, scenario.cameras.render,
                        background)
    capture = RigCapture(cams, world)
    log_ = RunLog()
    with Stages(log_.wall).timed("calibration"):  # the station's calibration when it is not cached yet
        vs = VisualServoing(_rig_for_vision(scenario, cams), vision_settings)
    split = ErrorSplit(cams.true_rig("mm"), cams.left.bouguet, cams.right.bouguet, scenario.scene.target_diameter_mm,
                       vision_settings.triangulation, vision_settings.iterations, scenario.scene.T_drawnL_camL)
    home_mm = np.array(irc5.wobj.from_base(kin.forward(q_home)).trans)
    timing = ProducerTiming(skew_s=scenario.cameras.capture.skew_s, processing_s=scenario.timing.processing_s)
    return Bench(scenario, name, make_program, scene, kin, irc5, sink, link, operator, world, cams, capture, vs, split,
                 home_mm, irc5.wobj.T_base_obj, timing, log_, started, owns_cams=kept is None)


class CycleLog:
    """The producer's cycles into the run's log: each decision measured against the truth (and recorded), each
    cycle's frame appended when the producer has sent it."""

    def __init__(self, bench: Bench, env, recorder, stages: Stages):
        self.b, self.env, self.recorder, self.stages = bench, env, recorder, stages
        self.current: dict | None = None

    def decision(self, c: Cycle) -> None:
        with self.stages.timed("measurement"):  # the truth beside the decision: the error split, the pose's
            self._measure(c)
        if self.recorder is not None:
            with self.stages.timed("recording"):
                self.recorder.frame(c.t_left, c.left, c.right, c.decision, self.current)

    def _measure(self, c: Cycle) -> None:
        b, d = self.b, c.decision
        self.current = cycle = {
            "k": c.k, "t_left": c.t_left, "t_right": c.t_right, "t_decided": self.env.now, "state": d.state.value,
            "true_mm": (b.operator.p_m(c.t_left) * 1000.0).tolist(),
            "raw_mm": None if d.raw_mm is None else d.raw_mm.tolist(),
            "sent": None if d.send is None else [float(v) for v in d.send],
            "step_limited": d.step_scaled, "xL": d.detection.xL, "xR": d.detection.xR,
            "blobs": len(d.detection.left_blobs)}
        if d.pose is not None:  # the pose target: the pair's pose against the truth at the left image's instant
            cycle.update(pose_terms(d.pose, b.operator.R(c.t_left)))
            cycle["t_pose"] = c.t_right + b.timing.skew_s + min(b.scenario.timing.pose_s, b.timing.processing_s)
        if d.raw_mm is not None and d.pixels is not None and np.all(np.isfinite(d.raw_mm)):
            cycle.update(b.split.terms(d.raw_mm, d.pixels, b.operator.p_m(c.t_left), b.operator.p_m(c.t_right)))

    def cycle(self, c: Cycle) -> None:
        cycle, self.current = self.current, None
        if c.text is not None:
            self.b.log.sent_texts.append(c.text)
            cycle["t_sent"] = c.t_sent
        self.b.log.cycles.append(cycle)


class Sampler:
    """The run's samples at ``[timing] metrics_hz``: the world advanced to each instant, the TCP in Wobj_camera, the
    target, the joints (and the orientations for a pose target); recorded, and the progress told."""

    def __init__(self, bench: Bench, recorder, stages: Stages, progress):
        self.b, self.recorder, self.stages, self.progress = bench, recorder, stages, progress
        self.pose_target = bench.vision.settings.pose is not None

    def process(self, env):
        b, log_ = self.b, self.b.log
        world = b.world
        period = 1.0 / b.scenario.timing.metrics_hz
        while True:
            world.advance_to(env.now)
            with self.stages.timed("measurement"):
                self._sample(env.now)
            if self.recorder is not None:
                with self.stages.timed("recording"):
                    self.recorder.sample(env.now, world, log_)
            if self.progress is not None:
                self.progress(env.now)
            yield env.timeout(period)

    def _sample(self, now: float) -> None:
        """One sample of the truth and the robot at ``now`` into the run's log (the stage "measurement")."""
        b, log_ = self.b, self.b.log
        world, wobj, operator = b.world, b.wobj, b.operator
        tcp = world.tcp_base()
        log_.t.append(now)
        log_.tcp_wobj_mm.append((np.asarray(wobj.actInv(tcp)) * 1000.0).tolist())
        log_.target_mm.append(operator.p_mm(now).tolist())
        if self.pose_target:
            R_wobj_tcp = np.array(wobj.rotation).T @ world.tcp_rotation_base()
            log_.tcp_q.append(Rotation.from_matrix(R_wobj_tcp).as_quat(scalar_first=True).tolist())
            log_.target_q.append(operator.R(now).as_quat(scalar_first=True).tolist())
        log_.q.append(world.joints().tolist())
        log_.qd.append(world.joint_speeds().tolist())


def run_bench(b: Bench, recorder=None, progress=None) -> tuple[RunLog, IRC5, World]:
    """Run a built bench on one SimPy clock for the scenario's duration: the controller's program, the sensor's
    own loop where the transport has one (EGM), the producer and the sampler."""
    log_, scenario = b.log, b.scenario
    stages = Stages(log_.wall)
    b.irc5.latency = log_.latency
    env = simpy.Environment()
    cycles = CycleLog(b, env, recorder, stages)
    actor = ProducerActor(b.capture, b.vision, b.sink, b.timing, home_mm=b.home_mm, on_decision=cycles.decision,
                          on_cycle=cycles.cycle, overlap=True)

    def producer_process(env):
        for pause in actor.steps(lambda: env.now):
            yield env.timeout(pause)

    env.process(run_simpy(env, b.irc5, b.make_program(b.irc5, b.link), name=b.name))
    if hasattr(b.sink, "process"):  # a streaming sensor (EGM) has a loop of its own
        env.process(b.sink.process(env))
    env.process(producer_process(env))
    env.process(Sampler(b, recorder, stages, progress).process(env))
    w_motion0 = time.perf_counter()
    worker = b.capture.worker
    busy0, waited0 = (worker.busy_s, worker.waited_s) if worker is not None else (0.0, 0.0)
    try:
        env.run(until=scenario.duration_s)
        b.world.advance_to(scenario.duration_s)
        if worker is not None:
            worker.drain()  # an image asked for before the end fails the run as it would have at its instant
    finally:
        from twin.experiment.metrics import latency_rows

        log_.latency_rows = latency_rows(log_.cycles, log_.latency, scenario.duration_s)
        if recorder is not None:
            with stages.timed("recording"):
                try:
                    recorder.latency(log_.latency_rows)
                    recorder.frames(log_.cycles, log_.latency)
                finally:
                    recorder.close()  # the columns kept during the run are sent here
        log_.capture = {"render": scenario.cameras.render, **b.cams.render_counts()}
        if b.owns_cams:
            b.cams.close()
    wall = log_.wall
    wall["total"] = time.perf_counter() - b.started
    wall["physics"] = b.world.wall_s
    wall["render"] = b.capture.render_s
    wall["vision"] = actor.wall["vision"]
    wall["protocol"] = actor.wall["protocol"]
    # the simulation's thread: every stage but what the rig's worker did beside it (its render and the vision),
    # and the time it waited for the worker ("waiting"); the stages then add up to more than the loop's wall time
    on_worker = 0.0
    if worker is not None:
        wall["waiting"] = worker.waited_s - waited0
        on_worker = worker.busy_s - busy0
    accounted = sum(v for k, v in wall.items() if k not in ("total", "motion", "calibration")) - on_worker
    wall["motion"] = max(0.0, (time.perf_counter() - w_motion0) - accounted)  # the controller, the planner, SimPy
    log_.received_texts = list(b.link.received)
    log_.pending = b.sink.in_flight()
    return log_, b.irc5, b.world


def simulate(scenario: Scenario, run_dir: Path, recorder_factory=None, progress=None,
             transport=None, kept=None, background: bool | None = False) -> tuple[RunLog, IRC5, World]:
    """Run a scenario in simulated time with its files in ``run_dir``: `build`, then `run_bench`.

    ``recorder_factory(scene, T_base_wobj, cameras, vision)`` makes a recorder (`twin.experiment.record.Recorder`)
    once the world exists; it is closed before this returns. ``progress(t)`` is called with the simulated time.
    ``transport(directory, names, feedback, scenario)`` gives the producer's `FrameSink` and the program's
    `FrameSource` (`controller.transport.base`); the default is the scenario's (``[controller] transport``, from
    `controller.transport.registry`).
    """
    b = build(scenario, run_dir, transport, kept, background)
    recorder = None
    if recorder_factory is not None:
        with Stages(b.log.wall).timed("recording"):  # its set-up (Rerun's import, the static entities)
            recorder = recorder_factory(b.scene, b.wobj, b.cams, b.vision)
    return run_bench(b, recorder, progress)


def run(scenario: Scenario, out: Path, record: bool = True, make_plots: bool = True, progress: bool = False,
        stream_to: str | None = None, kept=None, background: bool | None = None) -> dict:
    """Simulate a scenario and write ``metrics.json``, ``timing.json``, ``events.log``, ``samples.csv``,
    ``latency.csv`` (each frame's stages), ``run.rrd`` and ``plots/*.png`` into ``out``; returns the metrics (with the timing under "timing").
    ``stream_to``: a Rerun gRPC proxy (``rerun+http://HOST:PORT/proxy``) that receives the recording live too.
    ``kept``: a `twin.world.kept.KeptStations` to take the station's scene and rig from (a sweep's runs).
    ``background``: render and decide on the rig's own thread (`build`; None: in the region mode)."""
    import json

    from tqdm import tqdm

    from twin.experiment.metrics import compute
    from twin.experiment.record import Recorder, check_out_dir, plots, write_atomic

    out = check_out_dir(Path(out))
    if record:
        regular_or_absent(out / "run.rrd", "remove it or choose another --out")
    bar = tqdm(total=round(scenario.duration_s, 2), unit="sim s", disable=not progress, leave=False,
               bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]")
    last = [0.0]

    def tick(t):
        if t - last[0] >= 0.2:
            bar.update(round(t - last[0], 3))
            last[0] = t

    writer = None
    if record:  # the recording's writer starts now: its import of Rerun overlaps the building of the world
        from twin.experiment.rrd_writer import RrdWriter, framing

        cfg = scenario.scene  # the eye starts on the arc's cameras and the robot (its base and its reach upward)
        eye = framing([cfg.T_world_camL.translation, cfg.T_world_camR.translation, (0.0, 0.0, 0.0), (0.0, 0.0, 0.8)])
        writer = RrdWriter(out / "run.rrd", f"{scenario.name}-seed{scenario.seed}", stream_to, eye=eye)
    factory = (lambda scene, wobj_T, cams, vision: Recorder(writer, scenario, scene, wobj_T, cams, vision)
               if record else None)
    try:
        log_, irc5, world = simulate(scenario, out, recorder_factory=factory, progress=tick if progress else None,
                                     kept=kept, background=background)
    finally:
        bar.close()
        if writer is not None and not writer.closed:
            writer.abort()  # the run ended before its recorder was made or closed
    metrics = compute(log_, irc5, scenario, log_.pending)
    write_atomic(out / "metrics.json", json.dumps(metrics, indent=2, sort_keys=True))
    # wall-clock figures vary from run to run: they go beside metrics.json, which is repeatable
    timing = {"wall_s": {k: round(v, 4) for k, v in log_.wall.items()}, "capture": log_.capture,
              "real_time_factor": round(scenario.duration_s / max(log_.wall["total"], 1e-9), 4),
              "physics_steps": world.steps}
    write_atomic(out / "timing.json", json.dumps(timing, indent=2, sort_keys=True))
    metrics = {**metrics, "timing": timing}
    from twin.experiment.metrics import stages_of

    stages = stages_of(log_.latency_rows)
    write_atomic(out / "latency.csv", ",".join(["frame", *(f"{st.replace(' ', '_')}_s" for st in stages)]) + "\n" + "".join(
        ",".join([str(r["frame"]), *(f"{r[st]:.6f}" for st in stages)]) + "\n"
        for r in log_.latency_rows))
    write_atomic(out / "samples.csv", "t_s,tcp_x_mm,tcp_y_mm,tcp_z_mm,target_x_mm,target_y_mm,target_z_mm\n" + "".join(
        f"{t:.4f},{a[0]:.4f},{a[1]:.4f},{a[2]:.4f},{b[0]:.4f},{b[1]:.4f},{b[2]:.4f}\n"
        for t, a, b in zip(log_.t, log_.tcp_wobj_mm, log_.target_mm)))
    if make_plots:
        plots(out / "plots", log_, metrics)
    return metrics

