"""The `thesis` preset is appendix A, frame by frame (issue 12): against the literal model of the MATLAB
(`tests/vision/matlab_model.py`) over rendered 1280 x 960 sequences that exercise every branch.

Agreement on every frame: the state as MATLAB prints it, the left and right centroids (1-based pixels, NaN
included), the vector sent within 1e-6 mm, VabsOld within 1e-6 mm (NaN where MATLAB holds NaN).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.vision.matlab_model import MatlabVisualServoing
from twin.station.config import CAMERA_NAMES, Distractor, SceneConfig
from twin.world.cameras import C270Rig
from twin.world.scene import Scene
from vision.pipeline import VisualServoing
from vision.presets import PRESETS
from vision.replay import frame_row

VECTOR_MM = 1e-6
IP = np.array([-220.0, 175.0, 1500.0])  # the thesis's initial point (VabsOld at start)
DT, SKEW = 0.2, 0.071
HIDDEN = np.array([0.0, 0.0, -3000.0])  # behind the cameras: not in either image


def hold(p, n):
    return [np.asarray(p, float)] * n


def ramp(a, b, n):
    return [np.asarray(a, float) + (np.asarray(b, float) - np.asarray(a, float)) * k / (n - 1) for k in range(n)]


def start_then(moves):
    """At the initial point for eight frames (start, six of initialisation), then ``moves``."""
    return hold(IP, 8) + moves


#: name -> (left-camera positions per frame in mm, the right image's displacement over the 71 ms in mm,
#: distractors). The right image is rendered at the position plus that displacement; a frame given as a pair
#: (left position, right position) says both.
SEQUENCES = {
    "absent target": (hold(HIDDEN, 4) + hold(IP, 3), (0, 0, 0), ()),
    "slow start at the initial point": (ramp(IP + [330, -200, 150], IP + [40, -30, 0], 8) + hold(IP, 8), (0, 0, 0), ()),
    "initialisation and tracking": (start_then(ramp(IP, IP + [160, -120, 90], 10)), (3, -2, 2), ()),
    "steps beyond the limiter": (start_then([IP + [150, 0, 0], IP + [150, 0, 0], IP + [-60, 120, 0], IP + [-60, 120, 200],
                                             IP + [100, -100, -150], IP]), (0, 0, 0), ()),
    # a white object in the right image only, in the target's rows: the band's centroid lands between the two and
    # the triangulated point is implausible (an outlier); the target moves onto and off that row
    "outliers": (start_then([IP + [0, 0, 0], IP + [0, 30, 0], IP + [0, 60, 0], IP + [0, 90, 0], IP + [0, 60, 0]]),
                 (0, 0, 0), (Distractor((735.0, 235.0, 1500.0), 60.0),)),
    "out of workspace": (start_then(ramp(IP, IP + [560, 0, 0], 8)), (0, 0, 0), ()),
    "small white distractor": (start_then(ramp(IP, IP + [60, 0, 0], 5)), (0, 0, 0),
                               (Distractor((-60.0, 175.0, 1500.0), 40.0),)),
    "large white distractor": (hold(IP, 3) + hold(IP + [30, 0, 0], 3), (0, 0, 0),
                               (Distractor((250.0, -250.0, 1700.0), 120.0),)),
    "target leaving the right image first": (start_then(ramp(IP, [-600.0, 175.0, 1300.0], 9)), (0, 0, 0), ()),
    # 1.5 m/s downward: the right image, 71 ms later, shows the target ~100 px lower, out of the +-4-row band
    "fast vertical moves leave the band": (start_then([(IP, IP + [0, 110, 0]), (IP + [0, 110, 0], IP + [0, 220, 0]),
                                                       IP + [0, 220, 0], IP + [0, 200, 0], IP + [0, 180, 0],
                                                       IP + [0, 160, 0], IP + [0, 150, 0], IP + [0, 140, 0],
                                                       IP + [0, 130, 0]]), (0, 0, 0), ()),
}


def render(positions, shift, distractors):
    cfg = SceneConfig(distractors=tuple(distractors))
    scene = Scene.build(cfg)
    pairs = []
    with C270Rig(scene) as rig:
        for k, p in enumerate(positions):
            t = k * DT
            p, q = (p if isinstance(p, tuple) else (p, np.asarray(p) + (np.asarray(shift) if p[2] > 0 else 0.0)))
            scene.set_target(np.asarray(p) / 1000.0)
            left = rig.image(CAMERA_NAMES[0], t)
            scene.set_target(np.asarray(q) / 1000.0)
            right = rig.image(CAMERA_NAMES[1], t + SKEW)
            pairs.append((left, right))
        truth = rig.true_rig("mm")
    return pairs, truth


def bouguet(rig) -> dict:
    out = {"om": list(rig.om), "T": list(rig.T)}
    for side, cam in (("left", rig.left), ("right", rig.right)):
        out.update({f"fc_{side}": list(cam.fc), f"cc_{side}": list(cam.cc), f"kc_{side}": list(cam.kc),
                    f"alpha_c_{side}": float(cam.alpha_c)})
    return out


def _num(s):
    return math.nan if s in ("", None) else float(s)


def _same(a, b, tol=0.0):
    if a is None or b is None:
        return a is None and b is None
    a, b = np.asarray(a, float), np.asarray(b, float)
    return bool(np.all((np.isnan(a) & np.isnan(b)) | (np.abs(a - b) <= tol)))


@pytest.fixture(scope="module")
def runs():
    out = {}
    for name, (positions, shift, distractors) in SEQUENCES.items():
        pairs, truth = render(positions, shift, distractors)
        model = MatlabVisualServoing(bouguet(truth))
        vs = VisualServoing(truth, PRESETS["thesis"])
        frames = []
        for k, (left, right) in enumerate(pairs):
            d = vs.step(left, right, t=k * DT)
            frames.append((model.frame(left, right), frame_row(f"{k:03d}", vs, d), d))
        out[name] = (frames, model)
    return out


@pytest.mark.parametrize("name", list(SEQUENCES))
def test_thesis_preset_equals_the_matlab_model_on_every_frame(runs, name):
    frames, _ = runs[name]
    for k, (m, row, d) in enumerate(frames):
        where = f"{name}, frame {k}"
        assert row["state"] == m["state"], where
        assert row["n_left"] == m["n_left"] and row["area_left"] == m["area_left"], where
        assert _same([_num(row["left_x"]), _num(row["left_y"])], m["xL"]), (where, row, m["xL"])
        right = None if row["right_x"] == "" else [_num(row["right_x"]), _num(row["right_y"])]
        assert _same(right, m["xR"]), (where, right, m["xR"])
        sent = None if d.send is None else list(d.send)
        assert _same(sent, m["sent"], VECTOR_MM), (where, sent, m["sent"])
        assert row["vabsold_x_mm"] != "", where  # MATLAB's VabsOld holds a value after every frame (issue 24)
        old = [_num(row[f"vabsold_{a}_mm"]) for a in "xyz"]
        assert _same(old, m["VabsOld"], VECTOR_MM), (where, old, m["VabsOld"])


def test_the_sequences_exercise_every_branch(runs):
    """Each of the thesis's printed states occurs, a NaN flows, the limiter and the outlier gate act."""
    states = {m["state"] for frames, _ in runs.values() for m, _, _ in frames}
    assert states == {"Target not detected", "Take target to the initial point", "Initialization", "Triangulating",
                      "Target out of workspace"}
    nan_frames = [(n, k) for n, (frames, _) in runs.items() for k, (m, _, _) in enumerate(frames)
                  if m["xR"] is not None and math.isnan(m["xR"][0])]
    assert {n for n, _ in nan_frames} >= {"target leaving the right image first", "fast vertical moves leave the band"}
    limited = [d.step_scaled for d in (x[2] for x in runs["steps beyond the limiter"][0])]
    assert any(limited)
    outl = runs["outliers"][0]
    def outlier(v):  # A.1's box: z in [0, 2000), |y| < 650, |x| < 750
        return v[2] >= 2000 or v[2] < 0 or abs(v[1]) >= 650 or abs(v[0]) >= 750

    assert any(m["Vabs"] is not None and outlier(m["Vabs"]) for m, _, _ in outl), "an outlier was triangulated"


def test_a_nan_point_holds_vabsold_nan_and_zeroes_the_window(runs):
    """After an empty right band MATLAB holds VabsOld = NaN for a frame and sends zeros while the window holds NaN."""
    frames, _ = runs["fast vertical moves leave the band"]
    k0 = next(k for k, (m, _, _) in enumerate(frames) if m["xR"] is not None and math.isnan(m["xR"][0]))
    assert math.isnan(frames[k0][0]["VabsOld"][0]), "VabsOld := VabsNew, a NaN"
    window = [m for m, _, _ in frames[k0:k0 + 7]]  # a NaN column stays in the six-point window this long
    assert all(m["sent"] == [0.0, 0.0, 0.0] for m in window)
    assert any(m["sent"] != [0.0, 0.0, 0.0] for m, _, _ in frames[k0 + 7:]), "and moves again once it is out"


def test_the_small_distractor_in_the_band_is_deleted_by_the_opening(runs):
    """The thesis opens the right image too: a speck under 2000 px in the band leaves the right centroid where the
    target alone puts it (the twin before issue 12 counted it, and moved the centroid)."""
    frames, _ = runs["small white distractor"]
    alone, _ = runs["steps beyond the limiter"]  # the target alone at the same place
    assert frames[0][0]["xR"] == alone[0][0]["xR"]
    from dataclasses import replace

    positions, shift, distractors = SEQUENCES["small white distractor"]
    pairs, truth = render(positions[:1], shift, distractors)
    s = PRESETS["thesis"]
    unopened = VisualServoing(truth, replace(s, detection=replace(s.detection, open_right=False)))
    assert unopened.step(*pairs[0]).detection.xR != tuple(frames[0][0]["xR"]), "the speck is in the band"


def test_twin_vision_writes_the_thesis_columns_for_recorded_frames(tmp_path):
    """`twin vision --images DIR --calibration FILE`: one row per frame with exactly the issue's columns, and
    the literal model agrees with every row (the calibration read back from OpenCV YAML)."""
    import csv
    import subprocess
    import sys

    import cv2

    from vision.calibration import load_stereo, save_yaml

    positions, shift, distractors = SEQUENCES["target leaving the right image first"]
    pairs, truth = render(positions, shift, distractors)
    for side in ("left", "right"):
        (tmp_path / "frames" / side).mkdir(parents=True)
    for k, (left, right) in enumerate(pairs):
        cv2.imwrite(str(tmp_path / "frames" / "left" / f"f{k:03d}.png"), left)
        cv2.imwrite(str(tmp_path / "frames" / "right" / f"f{k:03d}.png"), right)
    save_yaml(tmp_path / "stereo.yaml", truth, (1280, 960))
    r = subprocess.run([sys.executable, "-m", "twin.cli", "vision", "--images", str(tmp_path / "frames"), "--calibration",
                        str(tmp_path / "stereo.yaml"), "--out", str(tmp_path / "frames.csv")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "frames.csv", newline="") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
    assert reader.fieldnames == ("frame,state,n_left,area_left,left_x,left_y,right_x,right_y,x_mm,y_mm,z_mm,sent_x_mm,"
                                 "sent_y_mm,sent_z_mm,vabsold_x_mm,vabsold_y_mm,vabsold_z_mm").split(",")
    assert [row["frame"] for row in rows] == [f"f{k:03d}.png" for k in range(len(pairs))]
    model = MatlabVisualServoing(bouguet(load_stereo(tmp_path / "stereo.yaml")))
    for (left, right), row in zip(pairs, rows):
        m = model.frame(left, right)
        assert row["state"] == m["state"]
        sent = None if row["sent_x_mm"] == "" else [float(row[f"sent_{a}_mm"]) for a in "xyz"]
        assert _same(sent, m["sent"], VECTOR_MM)
    assert any(row["right_x"] == "nan" for row in rows), "the NaN of an empty band is written as nan"
