"""One producer (issues 11, 27): the same actor in simulated time and on the wall clock sends the same frames, through
the files and through a socket.

Recorded stereo pairs (rendered once, written as PNG with the station's true calibration as OpenCV YAML)
are replayed by `vision.producer.ProducerActor` twice: driven by SimPy against the emulated IRC5 in the
same process, and as `twin producer --images` against `twin consumer` in two OS processes around a
directory. The sequences of (frame, state, sent text) must be equal. With ``kalman-absolute`` the wall-clock
producer reads the robot's feedback file; the cycle is long enough (1.2 s of processing) that the robot
stands still at every CRobT on both clocks (an 80 mm step at v100 takes about 1 s), so the feedback is the same numbers.
"""

from __future__ import annotations

import csv
import re
import subprocess
import sys

import cv2
import numpy as np
import pytest
import simpy

from controller.irc5 import IRC5, RapidFileSource, run_simpy
from controller.programs import thesis
from controller.transport.files import Producer
from twin.cli.producer import home_mm
from twin.station.config import CAMERA_NAMES, SceneConfig
from twin.station.operator import Operator, OperatorSettings
from twin.world.cameras import C270Rig
from twin.world.scene import Scene
from vision.calibration import load_stereo, save_yaml
from vision.pipeline import VisualServoing
from vision.presets import at_width, resolve
from vision.producer import ProducerActor, ProducerTiming
from vision.sources import FolderSource, PairCapture

WIDTH = 640
PAIRS = 18
PERIOD_S = 0.35  # between recorded pairs
CASES = {"thesis": 0.05, "kalman-absolute": 1.2}  # preset: processing_s


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """Figure-eight pairs, left at t and right at t + 71 ms, and the rig's truth as stereo.yaml."""
    d = tmp_path_factory.mktemp("recording")
    cfg = SceneConfig(optics=SceneConfig().optics.at_width(WIDTH))
    scene = Scene.build(cfg)
    op = Operator(OperatorSettings("figure-eight"), seed=0)
    (d / "left").mkdir()
    (d / "right").mkdir()
    with C270Rig(scene) as rig:
        for k in range(PAIRS):
            t = 1.0 + k * PERIOD_S
            for side, name, dt in (("left", CAMERA_NAMES[0], 0.0), ("right", CAMERA_NAMES[1], 0.071)):
                scene.set_target(op.p_m(t + dt))
                cv2.imwrite(str(d / side / f"{k:03d}.png"), rig.image(name, t + dt))
        save_yaml(d / "stereo.yaml", rig.true_rig("mm"), (cfg.optics.width_px, cfg.optics.height_px))
    return d


def replay_simulated(recording, c, program, link, sink, settings, processing_s: float, after_s: float = 0.0) -> list[tuple]:
    """The recorded pairs through the one producer actor into ``sink``, the controller running ``program`` on
    ``link``, both in SimPy (and the sink's own process, EGM's sensor cycle, when it has one), ``after_s`` more
    seconds once the producer has ended: (frame, state, sent text) per cycle."""
    capture = PairCapture(FolderSource(recording))
    vs = VisualServoing(load_stereo(recording / "stereo.yaml"), settings)
    rows = []
    actor = ProducerActor(capture, vs, sink, ProducerTiming(processing_s=processing_s), home_mm=home_mm(SceneConfig()),
                          on_cycle=lambda cy: rows.append((capture.names[cy.k], cy.decision.state.value,
                                                           "" if cy.text is None else cy.text.strip())))
    env = simpy.Environment()

    def producer(env):
        for pause in actor.steps(lambda: env.now):
            yield env.timeout(pause)

    env.process(run_simpy(env, c, program(c, link)))
    if hasattr(sink, "process"):
        env.process(sink.process(env))
    done = env.process(producer(env))
    env.run(until=done)
    if after_s:
        env.run(until=env.now + after_s)
    assert c.fault is None, c.fault
    return rows


def simulated(recording, work, preset: str, processing_s: float) -> list[tuple]:
    feedback = "Feedback.txt" if resolve(preset).absolute else None
    link = RapidFileSource(work, feedback=feedback)
    link.bootstrap()
    settings = at_width(resolve(preset), WIDTH)
    sink = Producer(work, feedback=feedback, digits=settings.frame_digits)
    return replay_simulated(recording, IRC5(), thesis, link, sink, settings, processing_s)


def wall_clock(recording, work, preset: str, processing_s: float, record=None) -> list[tuple]:
    """``twin producer --images`` against ``twin consumer`` on ``work``; with ``record`` both record the session
    there (the consumer ended with Ctrl-C, so that it writes its side)."""
    import signal

    feedback = ["--feedback", "Feedback.txt"] if resolve(preset).absolute else []
    rec = [] if record is None else ["--record", str(record)]
    consumer = subprocess.Popen([sys.executable, "-m", "twin.cli", "consumer", "--dir", str(work), "--seconds", "120",
                                 *feedback, *rec], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        consumer.stdout.readline()  # the banner: the directory is bootstrapped
        frames = work.parent / f"{preset}-frames.csv"
        p = subprocess.run([sys.executable, "-m", "twin.cli", "producer", "--dir", str(work), "--images", str(recording),
                            "--vision-preset", preset, "--calibration", str(recording / "stereo.yaml"),
                            "--processing-s", str(processing_s), "--frames", str(frames), *rec],
                           capture_output=True, text=True, timeout=180)
        assert p.returncode == 0, p.stderr
        if record is not None:
            consumer.send_signal(signal.SIGINT)
            out, err = consumer.communicate(timeout=120)
            assert "recorded into" in out and consumer.returncode == 0, err
    finally:
        if consumer.poll() is None:
            consumer.kill()
            consumer.communicate()
    with open(frames, newline="") as fh:
        return [(r["frame"], r["state"], r["sent"]) for r in csv.DictReader(fh)]


@pytest.mark.parametrize("preset", sorted(CASES))
def test_simulated_and_wall_clock_producers_send_the_same_frames(recording, tmp_path, preset):
    (tmp_path / "sim").mkdir()
    (tmp_path / "wall").mkdir()
    sim = simulated(recording, tmp_path / "sim", preset, CASES[preset])
    sent = [r for r in sim if r[2]]
    assert len(sim) == PAIRS and len(sent) >= PAIRS // 2, sim
    assert any(r[1] == "triangulating" and any(float(v) != 0.0 for v in r[2].split(":")) for r in sim), \
        "the replay moves the robot"
    record = tmp_path / "session" if preset == "thesis" else None
    wall = wall_clock(recording, tmp_path / "wall", preset, CASES[preset], record)
    assert wall == sim
    if record is not None:
        the_session_is_recorded_on_both_sides(record, len(sent))
    if resolve(preset).absolute:
        fb = (tmp_path / "wall" / "Feedback.txt").read_text().strip().split(":")
        assert int(fb[3]) == len(sent), "the wall-clock consumer reported every frame"
        assert np.all(np.isfinite([float(v) for v in fb[:3]]))


def the_session_is_recorded_on_both_sides(record, sent: int) -> None:
    """`--record DIR` on both sides (issue 27): each side's files, the two recordings under one id on the wall
    time line (Rerun's own reader), the frames matched across the processes in order, `twin view DIR` serving both."""
    import json

    from tests.twin.rrd import entities, rows_by_archetype
    from twin.experiment.wall_record import join

    with open(record / "producer" / "frames.csv", newline="") as fh:
        prod = list(csv.DictReader(fh))
    assert len(prod) == PAIRS and sum(1 for r in prod if r["t_sent"]) == sent
    with open(record / "consumer" / "stamps.csv", newline="") as fh:
        reads = [r for r in csv.DictReader(fh) if r["stage"] == "buffer read"]
    assert len(reads) == sent, "the controller read every frame the producer sent, and no other"
    import rerun.chunk as rc

    for side, must in (("producer", {"producer/cam_left/image", "cell/triangulated", "plots/frames/sent"}),
                       ("consumer", {"cell/tcp", "plots/joints/j1", "log/controller", "lanes/latency/buffer read"})):
        rrd = record / side / "run.rrd"
        (rec,) = rc.RrdReader(str(rrd)).recordings()
        assert rec.recording_id == "wall-session", rec
        have = {e.lstrip("/").replace("\\ ", " ") for e in entities(rows_by_archetype(rrd))}
        assert must <= have, (side, sorted(have))
    m = join(record)
    assert m["frames_matched"] == sent and json.loads((record / "wall_metrics.json").read_text()) == m
    with open(record / "latency.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == sent
    for r in rows:  # each frame's stages in order, across the two processes' clocks (one host: one Unix time)
        t = [float(r[k]) for k in ("left_exposure_t", "right_exposure_t", "frame_sent_t", "buffer_read_t",
                                   "move_planned_t")]
        assert t == sorted(t), r
    v = subprocess.run([sys.executable, "-m", "twin.cli", "view", str(record), "--seconds", "1", "--port",
                        str(_free_tcp_pair())], capture_output=True, text=True, timeout=120)
    assert v.returncode == 0 and "producer/run.rrd and" in v.stdout and "matched with the controller's" in v.stdout, \
        v.stdout + v.stderr


def _free_tcp_pair() -> int:
    """A port whose next one is free too (the viewer takes both)."""
    import socket

    from twin.cli.view import port_free

    while True:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            p = s.getsockname()[1]
        if p < 65534 and port_free(p + 1):
            return p


# ---------------------------------------------------------------------- the socket (issue 27)
def simulated_socket(recording, work, preset: str, processing_s: float) -> list[tuple]:
    """The same replay into the module thesis-socket over a loopback socket, both ends in SimPy."""
    from controller.programs import program
    from controller.transport.sockets import SocketLink, SocketProducer, free_port

    port = free_port()
    link = SocketLink(work, port)
    link.bootstrap()
    settings = at_width(resolve(preset), WIDTH)
    sink = SocketProducer(port, digits=settings.frame_digits, link=link)
    try:
        return replay_simulated(recording, IRC5(), program("thesis-socket"), link, sink, settings, processing_s)
    finally:
        sink.close()


def _consumer_socket(work, port: int, *extra):
    return subprocess.Popen([sys.executable, "-m", "twin.cli", "consumer", "--dir", str(work), "--transport", "socket",
                             "--socket-port", str(port), *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _producer_socket(recording, port: int, frames, *extra, timeout=180):
    return subprocess.run([sys.executable, "-m", "twin.cli", "producer", "--transport", "socket", "--controller",
                           f"127.0.0.1:{port}", "--images", str(recording), "--calibration",
                           str(recording / "stereo.yaml"), "--frames", str(frames), *extra],
                          capture_output=True, text=True, timeout=timeout)


def test_the_socket_sends_the_same_frames_on_both_clocks(recording, tmp_path):
    """`twin producer --transport socket` against `twin consumer --transport socket` (thesis-socket), two processes on
    the loopback, sends what the same actor sends through the same module in simulated time."""
    from controller.transport.sockets import free_port

    (tmp_path / "sim").mkdir()
    sim = simulated_socket(recording, tmp_path / "sim", "thesis", 0.05)
    assert len(sim) == PAIRS and any(r[1] == "triangulating" and r[2] for r in sim)
    port = free_port()
    consumer = _consumer_socket(tmp_path / "wall", port, "--seconds", "120")
    try:
        consumer.stdout.readline()  # the banner: the module is about to listen
        p = _producer_socket(recording, port, tmp_path / "wall.csv", "--processing-s", "0.05")
        assert p.returncode == 0, p.stderr
    finally:
        consumer.kill()
        consumer.communicate()
    with open(tmp_path / "wall.csv", newline="") as fh:
        wall = [(r["frame"], r["state"], r["sent"]) for r in csv.DictReader(fh)]
    assert wall == sim


def test_a_producer_that_goes_and_comes_back_and_a_controller_that_is_not_there(recording, tmp_path):
    """Producers that end, and one killed after it started: the module names each closed connection and accepts the
    next producer, which goes on without a restart of the controller; a controller nobody runs is one line after
    --timeout-s."""
    import signal

    from controller.transport.sockets import free_port

    port = free_port()
    consumer = _consumer_socket(tmp_path / "wall", port, "--seconds", "300")
    try:
        consumer.stdout.readline()
        first = _producer_socket(recording, port, tmp_path / "first.csv", "--max-frames", "4")
        assert first.returncode == 0 and "4 frame(s) sent" in first.stdout, first.stderr
        killed = subprocess.Popen([sys.executable, "-m", "twin.cli", "producer", "--transport", "socket", "--controller",
                                   f"127.0.0.1:{port}", "--images", str(recording), "--calibration",
                                   str(recording / "stereo.yaml")], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True)
        killed.stdout.readline()  # its banner: it is about to connect and send
        killed.send_signal(signal.SIGKILL)
        killed.communicate()
        third = _producer_socket(recording, port, tmp_path / "third.csv", "--max-frames", "6")
        assert third.returncode == 0 and "6 frame(s) sent" in third.stdout, third.stderr
        consumer.send_signal(signal.SIGINT)  # Ctrl-C: the consumer prints its summary
        out, err = consumer.communicate(timeout=60)
    finally:
        if consumer.poll() is None:
            consumer.kill()
            consumer.communicate()
    log = (tmp_path / "wall" / "events.log").read_text()
    assert log.count("Socket connection closed") >= 1 and " error " not in log, log
    taken = int(next(ln for ln in out.splitlines() if " frame(s), " in ln).split()[0])  # the summary
    assert taken >= 10, out
    nobody = free_port()
    r = _producer_socket(recording, nobody, tmp_path / "none.csv", "--timeout-s", "1", timeout=60)
    assert r.returncode != 0 and f"the controller at 127.0.0.1:{nobody} refused the connection" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


# ---------------------------------------------------------------------- EGM (issue 27)
def _producer_egm(recording, listen: int, frames, *extra):
    return subprocess.Popen([sys.executable, "-m", "twin.cli", "producer", "--transport", "egm", "--listen",
                             f"127.0.0.1:{listen}", "--images", str(recording), "--calibration",
                             str(recording / "stereo.yaml"), "--frames", str(frames), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _consumer_egm(work, port: int, *extra):
    return subprocess.Popen([sys.executable, "-m", "twin.cli", "consumer", "--dir", str(work), "--transport", "egm",
                             "--egm", f"127.0.0.1:{port}", "--at-home", *extra], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _free_udp_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _tcp(out: str) -> np.ndarray:
    line = next(ln for ln in out.splitlines() if ln.startswith("robot TCP at "))
    return np.array([float(v) for v in line.split()[3].split(":")])


def _wait_until_there_or_still(rws_url: str, goal_mm: np.ndarray) -> None:
    """Until the consumer's robot, read through its RWS (the real client) in Wobj_camera, is within 0.1 mm of
    ``goal_mm`` or stands still (three reads 0.2 s apart within 10 µm): the events the simulated run's settling
    time stands for, however loaded the machine (the bound only catches a hang)."""
    import time

    from abb_robot_client.rws import RWS

    from tests.controller.waiting import wait_for

    client = RWS(rws_url)
    reads = []

    def done():
        p = np.array(client.get_robtarget(wobj="Wobj_camera").trans)
        reads.append(p)
        if np.linalg.norm(p - goal_mm) < 0.1:
            return True
        time.sleep(0.2)
        return len(reads) >= 3 and max(np.linalg.norm(reads[-1] - q) for q in reads[-3:-1]) < 0.01

    try:
        wait_for(done, 120.0, "the consumer's robot to reach its last target", poll_s=0.0)
    finally:
        client.close()  # logged out and its connection closed: the consumer stops without waiting for it


def test_egm_sends_the_same_frames_on_both_clocks(recording, tmp_path):
    """`twin producer --transport egm` (the sensor, on abb-robot-client's EGM class) against `twin consumer --program
    egm-pose`, two processes on the loopback: the same frames as the same actor streaming to the same module in
    simulated time, and the robot ends where it ended there (each target is the reported pose plus the frame; the
    robot has settled at each frame on both clocks, so the paths differ by less than the 4 ms cycle's jitter)."""
    import signal

    from controller.programs import program
    from controller.transport.egm import EgmLink, EgmSensorSink

    settings = at_width(resolve("thesis"), WIDTH)
    sink = EgmSensorSink(digits=settings.frame_digits)
    link = EgmLink(tmp_path / "sim", sink.addr)
    link.sink, sink.link = sink, link
    link.bootstrap()
    c = IRC5(q0=IRC5().kin.robot.home_joints())
    try:
        sim = replay_simulated(recording, c, program("egm-pose"), link, sink, settings, 0.05, after_s=1.0)
    finally:
        sink.close()
    assert len(sim) == PAIRS and any(r[1] == "triangulating" and r[2] for r in sim) and sink.unbased == 0
    sim_tcp = np.array(c.crobt().trans)
    port = _free_udp_port()
    producer = _producer_egm(recording, port, tmp_path / "wall.csv", "--processing-s", "0.05")
    consumer = None
    try:
        assert "waiting for its first EgmRobot" in producer.stdout.readline()  # bound: the robot may send
        consumer = _consumer_egm(tmp_path / "wall", port, "--seconds", "120", "--rws", "127.0.0.1:0")
        head = [consumer.stdout.readline(), consumer.stdout.readline()]
        rws_url = re.search(r"RWS on (http://127\.0\.0\.1:\d+)/", "".join(head)).group(1)
        out_p, err_p = producer.communicate(timeout=180)
        assert producer.returncode == 0, err_p
        _wait_until_there_or_still(rws_url, sim_tcp)  # the simulated run's after_s, as an event
        consumer.send_signal(signal.SIGINT)
        out_c, err_c = consumer.communicate(timeout=60)
        out_c = "".join(head) + out_c
    finally:
        for proc in (producer, consumer):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.communicate()
    with open(tmp_path / "wall.csv", newline="") as fh:
        wall = [(r["frame"], r["state"], r["sent"]) for r in csv.DictReader(fh)]
    assert wall == sim
    assert "0 frame(s) before the robot's first pose" in out_p and "0 restart(s)" in out_p, out_p
    moved = np.linalg.norm(sim_tcp - np.array(IRC5(q0=IRC5().kin.robot.home_joints()).crobt().trans))
    assert moved > 5.0, "the replay moves the robot"
    assert np.linalg.norm(_tcp(out_c) - sim_tcp) < 0.5, (out_c, sim_tcp)


# ---------------------------------------------------------------------- the webcams (issue 27)
def test_webcams_as_the_thesis_set_them_played_from_a_recording(recording, tmp_path):
    """`twin producer --webcams` on two OpenCV captures of the recorded pairs (numbered images played as cameras,
    through OpenCV's own capture): the thesis's mode asked and what the driver did with it reported, each read
    timed, and the frames those of the same pairs read as files; a calibration made at another size is refused
    before the first frame, in one line."""
    (tmp_path / "sim").mkdir()
    sim = simulated(recording, tmp_path / "sim", "thesis", 0.05)
    work = tmp_path / "wall"
    work.mkdir()
    consumer = subprocess.Popen([sys.executable, "-m", "twin.cli", "consumer", "--dir", str(work), "--seconds", "120"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    cams = [str(recording / side / "%03d.png") for side in ("left", "right")]
    try:
        consumer.stdout.readline()
        p = subprocess.run([sys.executable, "-m", "twin.cli", "producer", "--dir", str(work), "--webcams", *cams,
                            "--calibration", str(recording / "stereo.yaml"), "--processing-s", "0.05",
                            "--frames", str(tmp_path / "wall.csv")], capture_output=True, text=True, timeout=180)
        assert p.returncode == 0, p.stderr
    finally:
        consumer.kill()
        consumer.communicate()
    with open(tmp_path / "wall.csv", newline="") as fh:
        wall = [(r["state"], r["sent"]) for r in csv.DictReader(fh)]
    assert wall == [(state, sent) for _, state, sent in sim]
    out = p.stdout
    for side in ("left", "right"):
        line = next(ln for ln in out.splitlines() if ln.startswith(f"producer: {side} camera"))
        assert f"{WIDTH} x 480 (asked 1280 x 960" in line and "brightness 53 refused" in line, line
    assert re.search(r"capture: left [\d.]+ ms, right [\d.]+ ms a frame \(median of 18\), skew [\d.]+ ms", out), out
    # a calibration at 1280 x 960 against cameras giving 640 x 480
    big = tmp_path / "big.yaml"
    save_yaml(big, load_stereo(recording / "stereo.yaml"), (1280, 960))
    r = subprocess.run([sys.executable, "-m", "twin.cli", "producer", "--dir", str(work), "--webcams", *cams,
                        "--calibration", str(big)], capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "the left camera gives 640 x 480 images, the calibration was made at 1280 x 960" in r.stderr, r.stderr
