"""Calibration that survives real photographs (issue 12, part 3): skipping and strict behaviour on corrupted
copies of board images, the classic detector as fallback, the board size found, uncertainties that cover the
true error, and warnings on view sets that cannot determine the focal length.

The boards are drawn by OpenCV through known pinholes (`tests.vision.synthetic.write_board_pairs`: f = 800 px,
principal point at the centre, a 70 mm baseline), so the truth is known exactly.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import json

import cv2
import numpy as np
import pytest

from tests.vision.synthetic import write_board_pairs
from vision.calibrate import CalibrationFailed, calibrate_pairs, detect_board_size, find_corners, read_pairs

PATTERN = (6, 5)


def _calibrate(folder, **kw):
    names, pairs, skipped = read_pairs(folder, **{k: v for k, v in kw.items() if k == "strict"})
    r = calibrate_pairs(pairs, PATTERN, 30.0, (640, 480), names=names, **kw)
    return r, skipped


@pytest.fixture
def corrupted(tmp_path):
    """Ten good pairs, then: a file that is not an image, an empty file, a pair without the board, and a left
    image without its right partner."""
    d = tmp_path / "photos"
    write_board_pairs(d, views=10, seed=4)
    (d / "left" / "20.png").write_bytes(b"not a png at all")
    shutil.copy(d / "right" / "00.png", d / "right" / "20.png")
    (d / "left" / "21.png").write_bytes(b"")
    shutil.copy(d / "right" / "01.png", d / "right" / "21.png")
    blank = np.full((480, 640), 90, np.uint8)
    cv2.imwrite(str(d / "left" / "22.png"), blank)
    cv2.imwrite(str(d / "right" / "22.png"), blank)
    shutil.copy(d / "left" / "02.png", d / "left" / "23.png")
    return d


def test_a_corrupted_folder_is_calibrated_with_one_line_per_skipped_file(corrupted):
    r, skipped = _calibrate(corrupted)
    reasons = {s["name"]: s["reason"] for s in skipped}
    assert set(reasons) == {"left/20.png", "left/21.png", "left/23.png"}
    assert "cannot be read as an image" in reasons["left/20.png"] and "no right/23.png" in reasons["left/23.png"]
    no_board = [v for v in r.view_reports if not v["used"]]
    assert [v["name"] for v in no_board] == ["22.png"] and "not found in the left and right image" in no_board[0]["reason"]
    assert r.views == 10 and abs(r.rig.baseline - 70.0) < 0.2


def test_strict_refuses_the_first_unusable_file(corrupted, tmp_path):
    with pytest.raises(CalibrationFailed, match="left/23.png: no right/23.png to pair it with.*--strict"):
        read_pairs(corrupted, strict=True)
    d = tmp_path / "noboard"
    write_board_pairs(d, views=10, seed=4)
    for side in ("left", "right"):
        cv2.imwrite(str(d / side / "22.png"), np.full((480, 640), 90, np.uint8))
    names, pairs, _ = read_pairs(d, strict=True)
    with pytest.raises(CalibrationFailed, match="22.png: board of 6x5 inner corners not found.*--strict"):
        calibrate_pairs(pairs, PATTERN, 30.0, (640, 480), names=names, strict=True)


def test_too_few_usable_pairs_is_an_error_that_says_how_many(tmp_path):
    write_board_pairs(tmp_path, views=4, seed=1)
    names, pairs, _ = read_pairs(tmp_path)
    with pytest.raises(CalibrationFailed, match="only 4 pair\\(s\\).*at least 6"):
        calibrate_pairs(pairs, PATTERN, 30.0, (640, 480), names=names)


def test_the_classic_detector_takes_over_where_the_sector_detector_fails(tmp_path):
    """A dim, low-contrast photograph (8 % of the contrast) defeats findChessboardCornersSB; the classic
    detector finds the board, and its refined corners are where SB puts them on the full-contrast image."""
    write_board_pairs(tmp_path, views=1, seed=2)
    img = cv2.imread(str(tmp_path / "left" / "00.png"), cv2.IMREAD_GRAYSCALE)
    dim = np.clip(128 + (img.astype(float) - 128) * 0.08, 0, 255).astype(np.uint8)
    ok_sb, _ = cv2.findChessboardCornersSB(dim, PATTERN, flags=cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY)
    assert not ok_sb, "the test image must defeat the sector detector"
    found, det = find_corners(dim, PATTERN)
    assert det == "classic"
    sb, det_sb = find_corners(img, PATTERN)
    assert det_sb == "sb"
    assert np.max(np.linalg.norm(found - sb, axis=1)) < 0.5


def test_board_auto_finds_the_size(tmp_path):
    write_board_pairs(tmp_path, views=3, seed=3)
    _, pairs, _ = read_pairs(tmp_path)
    assert detect_board_size([p[0] for p in pairs]) == PATTERN
    with pytest.raises(CalibrationFailed, match="no board size found"):
        detect_board_size([np.full((480, 640), 80, np.uint8)])


def test_uncertainties_cover_the_true_error(tmp_path):
    """Over 10 seeded view sets, |error| <= 2 standard deviations in at least 90 % of the cases, per parameter."""
    hits, n = {}, 10
    for seed in range(n):
        d = tmp_path / f"s{seed}"
        write_board_pairs(d, views=12, seed=seed)
        r, _ = _calibrate(d)
        s = r.std
        errs = {"fx_left": (r.rig.left.fc[0] - 800.0, s["fc_left"][0]), "fy_left": (r.rig.left.fc[1] - 800.0, s["fc_left"][1]),
                "cx_left": (r.rig.left.cc[0] - 319.5, s["cc_left"][0]), "cy_left": (r.rig.left.cc[1] - 239.5, s["cc_left"][1]),
                "fx_right": (r.rig.right.fc[0] - 800.0, s["fc_right"][0]),
                "cx_right": (r.rig.right.cc[0] - 319.5, s["cc_right"][0]),
                "Tx": (r.rig.T[0] + 70.0, s["T"][0]), "Tz": (r.rig.T[2], s["T"][2])}
        for k, (e, sd) in errs.items():
            assert sd > 0, k
            hits[k] = hits.get(k, 0) + (abs(e) <= 2.0 * sd)
    low = {k: v for k, v in hits.items() if v < 0.9 * n}
    assert not low, f"covered in fewer than 90 % of {n}: {low}"


def test_fronto_parallel_views_warn_and_name_the_views_to_add(tmp_path):
    write_board_pairs(tmp_path, views=10, seed=5, tilt_deg=2.0)
    r, _ = _calibrate(tmp_path)
    text = " ".join(r.warnings)
    assert "nearly fronto-parallel" in text and "add views tilted" in text
    assert "focal length is not determined" in text, r.std["fc_left"]


def test_views_at_one_distance_warn(tmp_path):
    write_board_pairs(tmp_path, views=10, seed=6, depth_mm=(550.0, 552.0))
    r, _ = _calibrate(tmp_path)
    assert any("at one distance" in w and "nearer and farther" in w for w in r.warnings)
    write_board_pairs(tmp_path / "good", views=10, seed=6)
    good, _ = _calibrate(tmp_path / "good")
    assert good.warnings == []


def test_twin_calibrate_images_reports_skips_and_warnings(corrupted, tmp_path):
    out = tmp_path / "cal"
    r = subprocess.run([sys.executable, "-m", "twin.cli", "calibrate", "--images", str(corrupted), "--board", "auto",
                        "--square", "30", "--model", "k1k2p", "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "6x5 inner corners found" in r.stdout and "views used     10 of 14 pair(s)" in r.stdout, r.stdout
    assert r.stdout.count("skipped") == 4
    report = json.loads((out / "report.json").read_text())
    assert report["views"] == 10 and len(report["pairs"]) == 14 and "std" in report
    strict = subprocess.run([sys.executable, "-m", "twin.cli", "calibrate", "--images", str(corrupted), "--board", "6x5",
                             "--square", "30", "--strict", "--out", str(tmp_path / "c2")], capture_output=True, text=True)
    assert strict.returncode == 2 and strict.stderr.count("\n") == 1 and "--strict" in strict.stderr
