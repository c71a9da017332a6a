"""VisualServoing on synthetic stereo sequences, and the folder frame source feeding it."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from tests.vision.synthetic import disc_image
from vision.camera import BouguetCamera, StereoRig
from vision.errors import SettingsError, VisionError
from vision.pipeline import State, VisualServoing
from vision.presets import PRESETS, preset
from vision.sources import FolderSource

W, H = 640, 480
F = 400 / np.tan(np.radians(30))  # the C270's 60 deg diagonal at 640 x 480
CAM = BouguetCamera((F, F), ((W - 1) / 2, (H - 1) / 2), image_size=(W, H))
RIG = StereoRig(CAM, CAM, (0.0, 0.0, 0.0), (-70.0, 0.0, 0.0))
RADIUS_MM = 60.0 * 2  # a ball large enough for the thesis's areas at half resolution


def pair(p_mm, rng, extra=()):
    discs_l, discs_r = [], []
    for q in (p_mm, *extra):
        q = np.asarray(q, float)
        r = F * RADIUS_MM / q[2]
        discs_l.append((F * q[0] / q[2] + CAM.cc[0], F * q[1] / q[2] + CAM.cc[1], r))
        discs_r.append((F * (q[0] - 70.0) / q[2] + CAM.cc[0], F * q[1] / q[2] + CAM.cc[1], r))
    return disc_image((H, W), discs_l, rng), disc_image((H, W), discs_r, rng)


P0 = np.array([-220.0, 175.0, 1500.0])


@pytest.mark.parametrize("name", sorted(n for n, s in PRESETS.items() if s.pose is None))  # the ball's presets
def test_a_sequence_goes_through_the_states(rng, name):
    vs = VisualServoing(RIG, name)
    far = vs.step(*pair(P0 + [400, -300, 0], rng))
    assert far.state is State.WAITING_FOR_START and far.send is None
    states, errs = [], []
    for k in range(10):
        d = vs.step(*pair(P0 + [5 * k, 0, 0], rng))
        states.append(d.state)
        errs.append(d.raw_mm - (P0 + [5 * k, 0, 0]))
    errs = np.array(errs)
    if name == "thesis":
        # MATLAB's 1-based, rounded centroids in a 0-based model: X and Y biased by about Z/f (one pixel)
        assert np.all(np.abs(errs[:, :2].mean(axis=0) - 1500 / F) < 1.2), errs.mean(axis=0)
        assert np.all(np.abs(errs[:, 2]) < 40)
    else:
        assert np.all(np.abs(errs[:, :2]) < 0.5) and np.all(np.abs(errs[:, 2]) < 10), errs
    assert states[:6] == [State.INITIALISING] * 6 and states[6:] == [State.TRIANGULATING] * 4


def test_several_objects_and_not_detected_send_zero_vectors(rng):
    vs = VisualServoing(RIG, "subpixel")
    d = vs.step(*pair(P0, rng, extra=[P0 + [300, -250, 0]]))
    assert d.state is State.SEVERAL_OBJECTS and np.array_equal(d.send, np.zeros(3))
    empty = disc_image((H, W), [], rng)
    d = vs.step(empty, empty)
    assert d.state is State.NOT_DETECTED and np.array_equal(d.send, np.zeros(3))


def test_epipolar_mode_matches_along_the_true_line(rng):
    settings = PRESETS["subpixel"]
    from dataclasses import replace

    vs = VisualServoing(RIG, replace(settings, detection=replace(settings.detection, right_mode="epipolar")))
    d = vs.step(*pair(P0, rng))
    assert d.state is State.INITIALISING and np.allclose(d.raw_mm, P0, atol=[2, 2, 20])


def test_unknown_preset_suggests_the_closest():
    with pytest.raises(SettingsError, match="did you mean 'thesis'"):
        preset("thesys")


def test_folder_source_feeds_the_pipeline(tmp_path, rng):
    for side in ("left", "right"):
        (tmp_path / side).mkdir()
    for k in range(3):
        left, right = pair(P0 + [0, 10 * k, 0], rng)
        cv2.imwrite(str(tmp_path / "left" / f"{k:04d}.png"), left)
        cv2.imwrite(str(tmp_path / "right" / f"{k:04d}.png"), right)
    src = FolderSource(tmp_path)
    vs = VisualServoing(RIG)
    out = [vs.step(p.left, p.right) for p in src]
    assert len(out) == 3 and all(d.state is State.INITIALISING for d in out)
    (tmp_path / "right" / "0002.png").unlink()
    with pytest.raises(VisionError, match="do not pair up; unmatched: 0002.png"):
        FolderSource(tmp_path)


def test_folder_source_names_an_undecodable_file(tmp_path):
    for side in ("left", "right"):
        (tmp_path / side).mkdir()
        (tmp_path / side / "0000.png").write_bytes(b"not a png")
    with pytest.raises(VisionError, match="cannot decode"):
        FolderSource(tmp_path).read()
