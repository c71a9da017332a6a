"""Synthetic grayscale images for the vision tests: discs with soft edges on a dark noisy background."""

from __future__ import annotations

import numpy as np


def disc_image(shape, discs, rng=None, noise=3.0, fg=235.0, bg=45.0) -> np.ndarray:
    """uint8 image with discs ``(cx, cy, radius)`` (0-based pixel centres), edge coverage approximated linearly."""
    H, W = shape
    yy, xx = np.mgrid[0:H, 0:W].astype(float)
    img = np.full(shape, bg)
    for cx, cy, r in discs:
        cover = np.clip(r - np.hypot(xx - cx, yy - cy) + 0.5, 0.0, 1.0)
        img = np.maximum(img, bg + (fg - bg) * cover)
    if rng is not None and noise > 0:
        img = img + rng.normal(0.0, noise, shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def radius_for_area(area_px: float) -> float:
    return float(np.sqrt(area_px / np.pi))
