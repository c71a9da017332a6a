"""The closed loop: the robot follows, the protocol counts, the thesis's failure modes, repeatability."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from twin.station.lens import CaptureSettings
from twin.errors import ConfigError
from twin.experiment.loop import run, simulate
from twin.experiment.metrics import compute
from twin.station.operator import OperatorSettings
from twin.experiment.scenario import REGISTRY, CameraSettings, VisionSettings, load_toml, scenario
from twin.station.optics import C270Optics
from vision.filters import ThesisFilter

DATA = Path(__file__).parent / "data"


def small(sc, width=640, seconds=None):
    sc = sc.with_(scene=replace(sc.scene, optics=C270Optics().at_width(width)))
    return sc.with_(duration_s=seconds) if seconds else sc


def test_robot_follows_a_csv_step_within_the_derived_bound(tmp_path):
    """A CSV path: hold at the initial point, a 72 mm step, hold. The bound, per axis X and Y:

    expected robot displacement = what the thesis's filter sends for the noise-free target at the same
    capture times, minus what CRobT dropped of unfinished moves (both measured in the run); the noise
    of the triangulation enters the summed vectors as the difference of two noisy terms, so the
    displacement lies within 3 * sqrt(2) * sigma_tri (+1 mm for the servos) of that.
    """
    sc = small(scenario("thesis-demo").with_(operator=OperatorSettings(str(DATA / "step.csv"))), seconds=10.0)
    log, irc5, _ = simulate(sc, tmp_path)
    m = compute(log, irc5, sc, pending_frame=(tmp_path / "handshake" / "semaphoreA.txt").exists())
    replay = ThesisFilter()
    expected = np.zeros(3)
    for c in log.cycles:
        r = replay.step(np.array(c["true_mm"]))
        if r.send is not None:
            expected += r.send
    expected -= irc5.crobt_shortfall_mm
    tcp = np.array(log.tcp_wobj_mm)
    moved = tcp[-1] - tcp[0]
    sigma = np.array(m["triangulation_error_mm"]["rms"])
    for axis in (0, 1):
        assert abs(moved[axis] - expected[axis]) <= 3 * np.sqrt(2) * sigma[axis] + 1.0, (axis, moved, expected, sigma)
        assert np.sign(moved[axis]) == np.sign((60.0, -40.0)[axis]), "the robot moves the target's way"
    assert m["frames"]["lost"] == 0 and m["frames"]["read_twice"] == 0 and m["frames"]["out_of_order"] == 0
    assert m["frames"]["sent"] == m["frames"]["received"] + m["frames"]["in_flight"] > 30
    assert m["controller_fault"] is None


def test_same_seed_same_metrics_and_another_seed_differs(tmp_path):
    sc = small(scenario("tremor"), width=320, seconds=4.0)  # the seed draws the hand's tremor and the sensor noise
    sc = sc.with_(cameras=CameraSettings(capture=CaptureSettings(noise_sigma=3.0)))
    a = run(sc, tmp_path / "a", record=False, make_plots=False)
    b = run(sc, tmp_path / "b", record=False, make_plots=False)
    assert (tmp_path / "a" / "metrics.json").read_bytes() == (tmp_path / "b" / "metrics.json").read_bytes()
    c = run(sc.with_(seed=1), tmp_path / "c", record=False, make_plots=False)
    assert c["path_length_mm"] != a["path_length_mm"]
    del b


def test_a_second_white_object_stops_the_robot(tmp_path):
    sc = small(scenario("distractor"), seconds=4.0)
    m = run(sc, tmp_path, record=False, make_plots=False)
    assert set(m["vision"]["states"]) == {"several objects"}
    assert m["path_length_mm"]["robot"] < 0.1
    assert m["frames"]["sent"] > 10, "zero vectors are still sent, as the thesis does"


def test_a_target_outside_the_workspace_gets_zero_vectors(tmp_path):
    sc = small(scenario("thesis-demo").with_(operator=OperatorSettings(str(DATA / "out_of_workspace.csv"))),
               seconds=12.0)
    log, irc5, _ = simulate(sc, tmp_path)
    out = [c for c in log.cycles if c["state"] == "out of workspace"]
    assert len(out) >= 3
    assert all(c["sent"] == [0.0, 0.0, 0.0] for c in out)


def test_a_fast_operator_works_the_step_limiter(tmp_path):
    slow = run(small(scenario("figure-eight"), seconds=8.0), tmp_path / "slow", record=False, make_plots=False)
    fast = run(small(scenario("fast-operator"), seconds=8.0), tmp_path / "fast", record=False, make_plots=False)
    assert fast["vision"]["step_limited"] > slow["vision"]["step_limited"]
    assert fast["vision"]["step_limited"] >= 3


def test_drift_of_the_relative_design_is_measured(tmp_path):
    sc = small(scenario("steps"), seconds=11.0)  # one full square: the target is back where it started
    m = run(sc, tmp_path, record=False, make_plots=False)
    target_back = np.linalg.norm(np.array(json.loads((tmp_path / "metrics.json").read_text())["final_drift_mm"]))
    assert m["final_drift_norm_mm"] == pytest.approx(target_back)
    assert m["final_drift_norm_mm"] > 1.0, "the robot does not come back: drift"
    assert len(m["motion"]["crobt_shortfall_mm"]) == 3


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_every_registered_scenario_is_repeatable_and_clean(tmp_path, name):
    sc = small(REGISTRY[name], width=320, seconds=1.5)
    a = run(sc, tmp_path / "a", record=False, make_plots=False)  # simulate() raises on MuJoCo warnings
    b = run(sc, tmp_path / "b", record=False, make_plots=False)
    assert (tmp_path / "a" / "metrics.json").read_text() == (tmp_path / "b" / "metrics.json").read_text()
    assert a["vision"]["cycles"] >= 4
    del b


def test_scenario_toml(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('name = "mine"\nseed = 3\nduration_s = 2.0\n[scene]\nbaseline_mm = 120\nwidth_px = 320\n'
                 '[operator]\nname = "steps"\n[vision]\npreset = "subpixel"\n[timing]\nprocessing_s = 0.02\n')
    sc = load_toml(f)
    assert sc.name == "mine" and sc.scene.baseline_mm == 120 and sc.scene.optics.width_px == 320
    assert sc.operator.name == "steps" and sc.vision == VisionSettings("subpixel") and sc.timing.processing_s == 0.02
    f.write_text("[scene]\nbaseline = 120\n")
    with pytest.raises(ConfigError, match="unknown key\\(s\\) 'baseline' \\(did you mean 'baseline_mm'\\?\\)"):
        load_toml(f)
    with pytest.raises(ConfigError, match="did you mean 'figure-eight'"):
        scenario("figure-8")


def test_twin_run_writes_its_files(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "twin.cli", "run", "--seconds", "3", "--width", "320", "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    for name in ("metrics.json", "timing.json", "events.log", "samples.csv", "latency.csv", "run.rrd", "plots/tracking_error.png",
                 "plots/paths.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    assert "tracking error" in r.stdout and "frames" in r.stdout and "real-time factor" in r.stdout
    rerun = Path(sys.executable).parent / "rerun"
    if rerun.exists():  # the viewer's own reader accepts the recording and finds the entities
        v = subprocess.run([str(rerun), "rrd", "verify", str(out / "run.rrd")], capture_output=True, text=True)
        assert v.returncode == 0, v.stderr
        p = subprocess.run([str(rerun), "rrd", "print", str(out / "run.rrd")], capture_output=True, text=True)
        for entity in ("world/robot", "world/tcp_path", "station/cam_left/image", "plots/error/x_mm", "world/wobj_camera"):
            assert entity in p.stdout, entity


def test_producer_and_consumer_in_two_processes_on_the_wall_clock(tmp_path):
    d = tmp_path / "hs"
    d.mkdir()
    # both sides end on an event (5 frames sent; 5 taken and the robot at rest); --seconds only bounds a hang
    consumer = subprocess.Popen([sys.executable, "-m", "twin.cli", "consumer", "--dir", str(d), "--max-frames", "5",
                                 "--seconds", "300"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    producer = subprocess.run([sys.executable, "-m", "twin.cli", "producer", "--dir", str(d), "--max-frames", "5",
                               "--seconds", "300", "--width", "320", "--calibration", "truth"], capture_output=True,
                              text=True, timeout=400)
    out, err = consumer.communicate(timeout=400)
    assert producer.returncode == 0, producer.stderr
    assert "5 frame(s) sent" in producer.stdout, producer.stdout
    assert "5 frame(s), 6 move(s)" in out and " 90025 Frame limit" in out, out


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_every_registered_scenario_round_trips_through_toml(tmp_path, name):
    """One reader and one writer (`vision.config`) between the frozen values and the file a user edits."""
    from twin.experiment.scenario import save_toml

    save_toml(REGISTRY[name], tmp_path / "s.toml", comment=f"scenario {name}")
    assert load_toml(tmp_path / "s.toml") == REGISTRY[name]


def test_scenario_file_errors_name_the_key_and_the_closest(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("[cameras]\nbrightnes = 50\n")
    with pytest.raises(ConfigError, match="'brightnes' \\(did you mean 'brightness'\\?\\)"):
        load_toml(f)
    f.write_text("[controller]\nprogram = \"thesis-strikt\"\n")
    with pytest.raises(ConfigError, match="did you mean 'thesis-strict'"):
        load_toml(f)
    f.write_text("[timing]\nprocessing_s = \"fast\"\n")
    with pytest.raises(ConfigError, match="timing"):
        load_toml(f)


def test_the_triangulation_error_splits_into_calibration_centroids_and_skew(tmp_path):
    """The four parts add up to the error of every cycle; with the true rig the calibration part is zero, and a
    wrong calibration changes that part only (the images, hence the pixels, do not depend on it); the mounting
    part is the left camera's mounting error, zero for a station as drawn."""
    from twin.experiment.loop import simulate
    from twin.world.cameras import C270Rig
    from twin.world.scene import Scene
    from vision.calibration import save_yaml
    from vision.camera import StereoRig

    base = scenario("thesis-demo")
    sc = base.with_(duration_s=5.0, scene=replace(base.scene, optics=base.scene.optics.at_width(640)),
                    vision=replace(base.vision, calibration="truth"))
    log_truth, _, _ = simulate(sc, tmp_path / "truth")
    with C270Rig(Scene.build(sc.scene)) as rig:
        true = rig.true_rig("mm")
    wrong = StereoRig(true.left, true.right, true.om, (true.T[0] + 2.0, true.T[1], true.T[2]))
    save_yaml(tmp_path / "wrong.yaml", wrong, (640, 480))
    log_wrong, _, _ = simulate(sc.with_(vision=replace(sc.vision, calibration=str(tmp_path / "wrong.yaml"))),
                               tmp_path / "wrong")
    rows = [c for c in log_truth.cycles if "err_skew_mm" in c]
    assert len(rows) >= 10
    for c in rows:
        total = np.array(c["raw_mm"]) - np.array(c["true_mm"])
        parts = (np.array(c["err_calibration_mm"]) + np.array(c["err_centroid_mm"]) + np.array(c["err_skew_mm"])
                 + np.array(c["err_mounting_mm"]))
        assert np.allclose(parts, total, atol=1e-9)
        assert np.allclose(c["err_calibration_mm"], 0.0, atol=1e-12)
    wrong_rows = {c["k"]: c for c in log_wrong.cycles if "err_skew_mm" in c}
    assert any(np.linalg.norm(c["err_calibration_mm"]) > 1.0 for c in wrong_rows.values())
    for c in rows:
        w = wrong_rows[c["k"]]
        assert np.allclose(w["err_centroid_mm"], c["err_centroid_mm"], atol=1e-9)
        assert np.allclose(w["err_skew_mm"], c["err_skew_mm"], atol=1e-9)
        assert np.allclose(w["err_mounting_mm"], c["err_mounting_mm"], atol=1e-12)
    assert 0.5 < np.linalg.norm(rows[0]["err_mounting_mm"]) < 20.0, "the default station's left camera is off its drawing"
    from twin.station.mounting import MountingErrors

    drawn = sc.with_(scene=replace(sc.scene, mounting=MountingErrors.none()), duration_s=3.0)
    log_drawn, _, _ = simulate(drawn, tmp_path / "drawn")
    assert all(np.allclose(c["err_mounting_mm"], 0.0, atol=1e-12) for c in log_drawn.cycles if "err_mounting_mm" in c)
