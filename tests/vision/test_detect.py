"""Detection with the thesis's rules on synthetic discs: centroids, blob counts, the epipolar band, bad input."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from tests.conftest import scaled

from tests import tolerances as tol
from tests.vision.synthetic import disc_image, radius_for_area
from vision.detect import DetectionSettings, Detector, Outcome
from vision.errors import ImageError, SettingsError

SHAPE = (480, 640)
SUBPIXEL = DetectionSettings(round_centroid=False, pixel_origin=0, right_mode="blob", centroid="weighted")


def test_binary_centroid_is_limited_by_pixel_quantisation(rng):
    """The thesis's binary moments, unrounded: about 0.03 px RMS for a 5000 px disc, worst near 0.06 px."""
    det = Detector(DetectionSettings(round_centroid=False, pixel_origin=0))
    r = radius_for_area(5000)
    errs = []
    for _ in range(60):
        cx, cy = rng.uniform(100, 540), rng.uniform(100, 380)
        d = det.detect(*(2 * [disc_image(SHAPE, [(cx, cy, r)], rng)]))
        errs.append(np.hypot(d.xL[0] - cx, d.xL[1] - cy))
    assert 0.01 < np.sqrt(np.mean(np.square(errs))) < 0.05


def test_subpixel_centroid_of_a_5000_px_disc(rng):
    det = Detector(SUBPIXEL)
    r = radius_for_area(5000)
    worst = 0.0
    for _ in range(40):
        cx, cy = rng.uniform(100, 540), rng.uniform(100, 380)
        img = disc_image(SHAPE, [(cx, cy, r)], rng)
        d = det.detect(img, img)
        assert d.outcome is Outcome.DETECTED
        worst = max(worst, float(np.hypot(d.xL[0] - cx, d.xL[1] - cy)))
    assert worst < tol.CENTROID_PX


def test_thesis_centroid_is_rounded_and_one_based(rng):
    det = Detector(DetectionSettings())
    cx, cy = 300.3, 200.8
    img = disc_image(SHAPE, [(cx, cy, radius_for_area(6000))])
    d = det.detect(img, img)
    assert d.xL == (301.0, 202.0)  # round(300.3) + 1, round(200.8) + 1


def test_two_target_sized_blobs_are_several_objects(rng):
    r = radius_for_area(6000)
    img = disc_image(SHAPE, [(150, 200, r), (450, 260, r)], rng)
    d = Detector().detect(img, img)
    assert d.outcome is Outcome.SEVERAL_OBJECTS and len(d.left_blobs) == 2


@pytest.mark.parametrize("area, blobs", [(3000, 1), (1500, 0)])
def test_a_blob_under_the_area_is_not_detected(rng, area, blobs):
    img = disc_image(SHAPE, [(320, 240, radius_for_area(area))], rng)
    d = Detector().detect(img, img)
    assert d.outcome is Outcome.NOT_DETECTED
    assert len(d.left_blobs) == blobs  # under 2000 px bwareaopen removes it; under 4000 it is too small


def test_small_specks_are_removed_before_counting(rng):
    img = disc_image(SHAPE, [(320, 240, radius_for_area(6000)), (100, 100, 8.0), (550, 400, 12.0)], rng)
    d = Detector().detect(img, img)
    assert d.outcome is Outcome.DETECTED and len(d.left_blobs) == 1


@pytest.mark.parametrize("dy", [0, 1, 2, 3, 3.9, -3.9, 4.2, -4.2, 6, 9])
def test_band_search_finds_the_right_blob_within_four_rows(rng, dy):
    r = radius_for_area(6000)
    left = disc_image(SHAPE, [(330.25, 240.4, r)], rng)
    right = disc_image(SHAPE, [(290.25, 240.4 + dy, r)], rng)
    d = Detector(SUBPIXEL).detect(left, right)
    if abs(dy) <= 4:
        assert d.outcome is Outcome.DETECTED
        assert abs(d.xR[0] - 290.25) < 0.1 and abs(d.xR[1] - (240.4 + dy)) < 0.1
    else:
        assert d.outcome is Outcome.NOT_IN_RIGHT_BAND


def test_thesis_strip_takes_the_band_rows_only(rng):
    r = radius_for_area(6000)
    left = disc_image(SHAPE, [(330.0, 240.0, r)])
    right = disc_image(SHAPE, [(290.0, 250.0, r)])  # ten rows lower: the strip still cuts the blob
    d = Detector(DetectionSettings()).detect(left, right)
    assert d.outcome is Outcome.DETECTED
    assert d.xR[0] == 291.0  # column of the slice, 1-based
    assert 237 <= d.xR[1] <= 245  # the row stays inside the band (biased), not the blob's 251
    assert d.right_area == np.count_nonzero(right[236:245] > 153)


def test_region_of_interest_gives_the_full_image_result(rng):
    """A sequence with a distractor appearing away from the target: ROI and full passes agree frame by frame."""
    r = radius_for_area(6000)
    fast, full = Detector(SUBPIXEL), Detector(replace(SUBPIXEL, roi_margin_px=0))
    for k in range(12):
        discs = [(200 + 10 * k, 200 + 3 * k, r)]
        if k in (5, 6):
            discs.append((560, 80, r))  # a second object far from the ROI
        if k == 9:
            discs.append((200 + 10 * k + 2 * r + 20, 200 + 3 * k, r))  # one just beside the target
        img = disc_image(SHAPE, discs, rng)
        if k == 3:
            img[400:420, 500:520] = 250  # a speck (400 px, under bwareaopen's 2000) outside the region
        a, b = fast.detect(img, img), full.detect(img, img)
        assert a.outcome == b.outcome and a.xL == b.xL and a.left_area == b.left_area, k
        assert a.used_roi == (k not in (0, 5, 6, 7, 9, 10)), k  # the region holds where no other blob can be
    assert fast.roi_hits >= 6 and full.roi_hits == 0


@pytest.mark.parametrize(
    "left, right, message",
    [
        (np.zeros((480, 640, 3), np.uint8), None, "2-D grayscale"),
        (np.zeros((480, 640), np.float32), None, "uint8"),
        (np.zeros((0, 640), np.uint8), None, "empty"),
        (np.full((480, 640), 255, np.uint8), None, "saturated"),
        (np.zeros((480, 640), np.uint8), np.zeros((240, 320), np.uint8), "differ in size"),
        ([[0, 1], [2, 3]], None, "numpy array"),
    ],
)
def test_bad_images_raise_named_errors(left, right, message):
    with pytest.raises(ImageError, match=message):
        Detector().detect(left, left if right is None else right)


def test_bad_settings_are_named():
    with pytest.raises(SettingsError, match="valid are strip, blob, epipolar"):
        DetectionSettings(right_mode="stereo")
    with pytest.raises(SettingsError, match="threshold"):
        DetectionSettings(threshold=1.5)


def test_the_banded_opening_equals_the_whole_image_opening(rng):
    """The right image's opening is computed on a window around the band's white pixels, grown while a
    component meeting the band reaches its edge; it equals bwareaopen of the whole image (circles, long bars
    across the window's edges, snakes that leave and come back, blobs at the image's borders)."""
    import cv2

    d = Detector(DetectionSettings())
    for trial in range(scaled(200)):
        img = np.zeros((480, 640), np.uint8)
        for _ in range(int(rng.integers(1, 6))):
            cv2.circle(img, (int(rng.integers(0, 640)), int(rng.integers(0, 480))), int(rng.integers(3, 120)), 255, -1)
        for _ in range(int(rng.integers(0, 3))):
            pts = rng.integers(0, (640, 480), (int(rng.integers(2, 6)), 2)).astype(np.int32)
            cv2.polylines(img, [pts], False, 255, int(rng.integers(1, 12)))
        row = int(rng.integers(0, 480))
        r0, r1 = max(0, row - 4), min(480, row + 5)
        fast = d._opened_band(img, r0, r1, margin=int(rng.integers(1, 80)))
        assert np.array_equal(fast, d.opened(img)[r0:r1].astype(bool)), trial


def test_the_right_strip_is_the_mean_of_the_opened_bands_white_pixels(rng):
    """The thesis's right centroid (strip mode): numpy's mean of the indices of the white pixels of the opened
    image's band, bit for bit, and their count. Mostly one blob in the band's window (the fast path: no labels laid
    out) — discs big and small (under bwareaopen's 2000 px, cleared), across the window's and the image's edges —,
    and sometimes several or a bar that leaves the window (the general path)."""
    import cv2

    d = Detector(DetectionSettings())
    seen = {"one": 0, "empty": 0}
    for trial in range(scaled(300)):
        img = rng.normal(40, 6, (480, 640)).clip(0, 255).astype(np.uint8)
        for _ in range(1 if trial % 3 else int(rng.integers(2, 5))):
            cv2.circle(img, (int(rng.integers(-30, 670)), int(rng.integers(-30, 510))), int(rng.integers(5, 110)), 240,
                       -1, cv2.LINE_AA)
        if trial % 7 == 0:
            cv2.line(img, (int(rng.integers(0, 640)), 0), (int(rng.integers(0, 640)), 479), 250, 9)
        row = int(rng.integers(4, 476))
        c, n, clipped = d.right_strip(img, row, margin=int(rng.integers(8, 80)))
        strip = d.opened(img)[row - 4:row + 5].astype(bool)
        assert n == int(np.count_nonzero(strip)) and not clipped, trial
        if n == 0:
            seen["empty"] += 1
            assert c is None
            continue
        rows, cols = np.nonzero(strip)
        assert c == (float(cols.mean()), float(rows.mean() + (row - 4))), trial
        seen["one"] += 1
    assert seen["one"] > 20 and seen["empty"] > 20, seen
