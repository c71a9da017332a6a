"""The detector's labelling within the box of a mask's pixels (`vision.detect._label`, `_components`): the blobs,
labels and stats of OpenCV's labelling of the whole mask, bit for bit — one component (the fast path: no stats from
OpenCV) and several, on random masks of discs and speckle, with one and two threads."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vision.detect import Blob, _components, _label


def _masks(seed: int, count: int):
    rng = np.random.default_rng(seed)
    for k in range(count):
        H, W = (int(v) for v in rng.integers(8, 360, 2))
        m = np.zeros((H, W), np.uint8)
        for _ in range(int(rng.integers(0, 5)) if k % 4 else 1):  # every fourth mask one disc: the target
            cv2.circle(m, (int(rng.integers(0, W)), int(rng.integers(0, H))), int(rng.integers(1, 70)), 1, -1)
        if k % 3 == 0:
            m |= (rng.random((H, W)) > 0.98).astype(np.uint8)
        yield m


def _reference(m: np.ndarray, dx: int, dy: int):
    n, labels, stats, cents = cv2.connectedComponentsWithStats(m, connectivity=8, ltype=cv2.CV_32S)
    blobs = [Blob(int(stats[i, 4]), (float(cents[i][0]) + dx, float(cents[i][1]) + dy),
                  (int(stats[i, 0]) + dx, int(stats[i, 1]) + dy, int(stats[i, 2]), int(stats[i, 3]))) for i in range(1, n)]
    return n, labels, stats, blobs


@pytest.mark.parametrize("threads", [1, 2])
def test_labelling_in_the_pixels_box_is_the_whole_masks(threads):
    keep = cv2.getNumThreads()
    cv2.setNumThreads(threads)
    try:
        singles = several = 0
        for m in _masks(threads, 1500):
            n, labels, stats, blobs = _reference(m, 7, -3)
            assert _label(m, 7, -3) == blobs  # areas, boxes and centroids, exactly
            n2, labels2, stats2 = _components(m)
            assert n2 == n and np.array_equal(labels2, labels) and np.array_equal(stats2[1:], stats[1:])
            singles += n == 2
            several += n > 2
        assert singles > 300 and several > 300  # both paths taken
    finally:
        cv2.setNumThreads(keep)
