"""Vision room: target detection in a grayscale stereo pair (thesis appendix A.3-A.4, sections 2.8.2.3-5).

The thesis binarises at 0.6 of full scale (``im2bw``: white where the level is *above* 0.6), removes blobs
of fewer than 2000 px (``bwareaopen``, 8-connected), counts the blobs left in the left image
(``bwlabel``) and accepts the target when exactly one remains and its area exceeds 4000 px. The centroid
is the first moment of the white pixels, rounded to whole pixels and counted from 1 (MATLAB). In the right
image it takes the moments of the white pixels in the rows ``row_left - 4 .. row_left + 4`` only: its
"epipolar band" for a rectified rig.

Right-image matching modes:

- ``strip`` (thesis): moments of the white pixels inside the band rows. The row of such a centroid is
  biased toward the band's centre; the column is that of the blob's slice.
- ``blob``: the whole blob whose centroid row is within the band; refuses when none is.
- ``epipolar``: the whole blob nearest to the true epipolar line of a calibrated rig, within ``band_rows``
  pixels of it (done by the pipeline, which holds the rig; see `epipolar_distance`).

Speed: `Detector` keeps a region of interest around the last detection. The result is the same as a
full-image pass by construction: the image outside the region is read for its brightest pixel (when none is
white, only the region is thresholded; else the full image is thresholded and counted), the labelling runs on
the region only, and the detector falls back to the full image whenever another blob could exist outside
the region (at least ``min_blob_px`` white pixels outside it) or a component touches the region's inner
border.
"""

from __future__ import annotations

import enum
import logging
from dataclasses import dataclass

import cv2
import numpy as np

from vision.errors import ImageError, SettingsError

log = logging.getLogger(__name__)

RIGHT_MODES = ("strip", "blob", "epipolar")
CENTROIDS = ("binary", "weighted")
EMPTY_BAND = ("nan", "reject")
#: An image with more than this share of pixels at full scale is refused as saturated.
SATURATED_SHARE = 0.5


class Outcome(enum.Enum):
    DETECTED = "detected"
    NOT_DETECTED = "not detected"
    SEVERAL_OBJECTS = "several objects"
    NOT_IN_RIGHT_BAND = "not found in the right band"


@dataclass(frozen=True)
class DetectionSettings:
    """Detection constants; the defaults are the thesis's (appendix A.1, A.3, A.4)."""

    threshold: float = 0.6  # im2bw level, fraction of full scale
    min_blob_px: int = 2000  # bwareaopen
    min_target_px: int = 4000  # "Area" in VisualServoing.m
    band_rows: int = 4  # CofG's +-4 rows
    round_centroid: bool = True  # CofG rounds to whole pixels
    pixel_origin: int = 1  # MATLAB counts rows and columns from 1
    right_mode: str = "strip"
    roi_margin_px: int = 48  # region of interest kept around the last detection (0 = always full image)
    centroid: str = "binary"  # thesis: moments of the binary blob; "weighted": grey-level moments (sub-pixel)
    open_right: bool = True  # A.3: bwareaopen(I2b, 2000) on the right image too, before the band (strip mode)
    # A.4 with an empty band: "nan" gives round(0/0) = NaN, which flows on as MATLAB lets it (thesis);
    # "reject" calls the pair not detected
    empty_band: str = "nan"

    def __post_init__(self):
        if not 0.0 < float(self.threshold) < 1.0:
            raise SettingsError(f"threshold must be a fraction of full scale in (0, 1), got {self.threshold!r}")
        for name in ("min_blob_px", "min_target_px", "band_rows", "roi_margin_px"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or v < 0:
                raise SettingsError(f"{name} must be a whole number >= 0, got {v!r}")
        if self.pixel_origin not in (0, 1):
            raise SettingsError(f"pixel_origin must be 0 (OpenCV) or 1 (MATLAB), got {self.pixel_origin!r}")
        if self.centroid not in CENTROIDS:
            raise SettingsError(f"unknown centroid {self.centroid!r}: valid are {', '.join(CENTROIDS)}")
        if self.right_mode not in RIGHT_MODES:
            raise SettingsError(f"unknown right_mode {self.right_mode!r}: valid are {', '.join(RIGHT_MODES)}")
        if self.empty_band not in EMPTY_BAND:
            raise SettingsError(f"unknown empty_band {self.empty_band!r}: valid are {', '.join(EMPTY_BAND)}")

    @property
    def level(self) -> float:
        """The threshold in 8-bit grey levels: a pixel is white when its value is above this."""
        return self.threshold * 255.0


@dataclass(frozen=True)
class Blob:
    area: int
    centroid: tuple[float, float]  # (column, row), 0-based, sub-pixel
    bbox: tuple[int, int, int, int]  # x, y, w, h


@dataclass(frozen=True)
class Detection:
    """What the detector found in a pair. Centroids in the settings' pixel convention (see `pixel_origin`)."""

    outcome: Outcome
    left_blobs: tuple[Blob, ...] = ()
    left_area: int = 0
    right_blobs: tuple[Blob, ...] = ()
    xL: tuple[float, float] | None = None
    xR: tuple[float, float] | None = None
    right_area: int = 0
    used_roi: bool = False
    band_clipped: bool = False  # the band ran past the image: MATLAB stops there with an index error


def check_image(img, name: str) -> np.ndarray:
    """An 8-bit grayscale image, or an `ImageError` saying what it is instead."""
    if not isinstance(img, np.ndarray):
        raise ImageError(f"{name} image must be a numpy array, got {type(img).__name__}")
    if img.ndim != 2:
        raise ImageError(f"{name} image must be 2-D grayscale (H x W), got shape {img.shape}")
    if img.dtype != np.uint8:
        raise ImageError(f"{name} image must be uint8 (0..255), got {img.dtype}")
    if img.size == 0 or min(img.shape) < 8:
        raise ImageError(f"{name} image is empty or smaller than 8 x 8 px: shape {img.shape}")
    return img


def check_pair(left, right) -> tuple[np.ndarray, np.ndarray]:
    left = check_image(left, "left")
    right = check_image(right, "right")
    if left.shape != right.shape:
        raise ImageError(f"left and right images differ in size: {left.shape} vs {right.shape}")
    return left, right


def _saturation_guard(mask_count: int, img: np.ndarray, name: str) -> None:
    if mask_count > SATURATED_SHARE * img.size and np.count_nonzero(img == 255) > SATURATED_SHARE * img.size:
        share = np.count_nonzero(img == 255) / img.size
        raise ImageError(f"{name} image is saturated: {share:.0%} of its pixels are at 255 (check exposure and lighting)")


def _label_type(mask: np.ndarray) -> int:
    """16-bit labels (half the time of 32-bit ones) where no more than 65535 components can fit: 8-connected
    components need a background pixel between them, so at most a quarter of the pixels start one."""
    return cv2.CV_16U if mask.size <= 2 * 65535 else cv2.CV_32S


def _cc_stats(mask: np.ndarray):
    """``cv2.connectedComponentsWithStats`` (8-connected) of a 0/1 mask, labelled within the box of its pixels only:
    ``(x0, y0, n, labels, stats, column sums, row sums)`` of that box, whose corner (x0, y0) is moved to even
    coordinates — OpenCV labels 2 x 2 blocks (Spaghetti, BBDT), so from an even corner the box's labels, their order
    and their stats are the whole mask's (`tests/vision/test_labels.py`), at a cost per pixel labelled (a 205 x 205
    window's 140 us against 45 us for the target's own box) —; None for an empty mask. The stats' background row
    is left at zero; each component's sums are exact integers (its centroid is a sum over its area). One
    component — the target, nearly always — comes from the labels alone, the pixels' count and their sums by column
    and by row (a fifth of the stats' cost: 25 against 75 us for the target's 109 x 109 px); several through
    OpenCV's stats."""
    x, y, w, h = cv2.boundingRect(mask)
    if w == 0:
        return None
    x0, y0 = x - x % 2, y - y % 2
    sub = mask[y0:y + h, x0:x + w]
    ltype = _label_type(sub)
    n, lab = cv2.connectedComponents(sub, None, 8, ltype)
    if n == 2:
        cols = cv2.reduce(sub, 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel().astype(np.int64)
        rows = cv2.reduce(sub, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel().astype(np.int64)
        area = int(cols.sum())
        stats = np.zeros((2, 5), np.int32)
        stats[1] = (x - x0, y - y0, w, h, area)  # the one component's box is the pixels' box
        return x0, y0, n, lab, stats, [0, int(cols @ np.arange(len(cols)))], [0, int(rows @ np.arange(len(rows)))]
    n, lab, stats, cents = cv2.connectedComponentsWithStats(sub, connectivity=8, ltype=ltype)
    areas = [int(a) for a in stats[:, cv2.CC_STAT_AREA]]
    # OpenCV divides each integer sum by the area: the sum, exact, back from the centroid
    return (x0, y0, n, lab, stats, [round(float(cents[i][0]) * areas[i]) for i in range(n)],
            [round(float(cents[i][1]) * areas[i]) for i in range(n)])


def _components(mask: np.ndarray, got=None):
    """`cv2.connectedComponentsWithStats` (8-connected) of a 0/1 mask, labelled within the box of its pixels
    (`_cc_stats`, or ``got``, its result for this mask): the count, the labels and the stats of the whole mask, the
    same (the background's stats left at zero)."""
    got = _cc_stats(mask) if got is None else got
    if got is None:
        return 1, np.zeros(mask.shape, np.uint16), np.zeros((1, 5), np.int32)
    x0, y0, n, lab, stats, _, _ = got
    stats[1:, cv2.CC_STAT_LEFT] += x0
    stats[1:, cv2.CC_STAT_TOP] += y0
    labels = np.zeros(mask.shape, lab.dtype)
    labels[y0:y0 + lab.shape[0], x0:x0 + lab.shape[1]] = lab
    return n, labels, stats


def _white_sums(mask: np.ndarray) -> tuple[int, int, int]:
    """The count of a 0/1 (or boolean) mask's set pixels and the sums of their column and of their row indices,
    exact integers (a centroid ``(sum_x / n, sum_y / n)`` is then numpy's mean of ``np.nonzero``'s indices bit for
    bit: the mean of integers is their exact sum, divided once)."""
    m = mask.view(np.uint8) if mask.dtype == bool else mask
    cols = cv2.reduce(m, 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel().astype(np.int64)
    rows = cv2.reduce(m, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel().astype(np.int64)
    return int(cols.sum()), int(cols @ np.arange(len(cols))), int(rows @ np.arange(len(rows)))


def _label(mask: np.ndarray, dx: int = 0, dy: int = 0) -> list[Blob]:
    """The blobs (8-connected) of a 0/1 mask, their centroids and boxes moved by (dx, dy); labelled within the box
    of the mask's pixels (`_cc_stats`), each centroid the whole mask's as OpenCV gives it (its integer sum over its
    area, divided as OpenCV divides: bit for bit)."""
    got = _cc_stats(mask)
    if got is None:
        return []
    x0, y0, n, _, stats, sx, sy = got
    blobs = []
    for i in range(1, n):
        x, y, w, h, a = (int(v) for v in stats[i])
        blobs.append(Blob(a, ((sx[i] + a * x0) / a + dx, (sy[i] + a * y0) / a + dy), (x + x0 + dx, y + y0 + dy, w, h)))
    return blobs


def weighted_centroid(img: np.ndarray, blob: Blob, pad: int = 2) -> tuple[float, float]:
    """Grey-level centroid of a blob: moments of (I - background)+ over its box grown by ``pad`` pixels.

    The background is the median of the grown box's border. For a uniformly bright target with soft
    edges this is the centroid of its pixel coverage, free of the binary mask's quantisation.
    """
    x, y, w, h = blob.bbox
    H, W = img.shape
    x0, y0, x1, y1 = max(0, x - pad), max(0, y - pad), min(W, x + w + pad), min(H, y + h + pad)
    patch = img[y0:y1, x0:x1]
    border = np.concatenate([patch[0], patch[-1], patch[:, 0], patch[:, -1]])
    wgt = np.clip(patch.astype(np.float32) - np.float32(np.median(border)), 0.0, None)
    m = cv2.moments(wgt)
    if m["m00"] <= 0:
        return blob.centroid
    return (x0 + m["m10"] / m["m00"], y0 + m["m01"] / m["m00"])


def _max_outside(img: np.ndarray, roi: tuple[int, int, int, int]) -> int:
    """The brightest pixel of the image outside the box ``roi`` (x0, y0, x1, y1), 0 when the box is the image: one
    read of the image (``cv2.minMaxLoc`` of the rows above and below and of the columns beside), against the
    threshold's read and write and the count's read of the whole image."""
    x0, y0, x1, y1 = roi
    parts = (img[:y0], img[y1:], img[y0:y1, :x0], img[y0:y1, x1:])
    return int(max((cv2.minMaxLoc(p)[1] for p in parts if p.size), default=0))


def _touches_inner_border(blob: Blob, roi: tuple[int, int, int, int], shape) -> bool:
    x0, y0, x1, y1 = roi
    bx, by, bw, bh = blob.bbox
    H, W = shape
    return (bx <= x0 and x0 > 0) or (by <= y0 and y0 > 0) or (bx + bw >= x1 and x1 < W) or (by + bh >= y1 and y1 < H)


class Detector:
    """Finds the target in a stereo pair with the thesis's rules (see the module docstring)."""

    def __init__(self, settings: DetectionSettings | None = None):
        self.settings = settings or DetectionSettings()
        self._roi: tuple[int, int, int, int] | None = None
        self._mask: np.ndarray | None = None  # the left image's threshold, a buffer kept between pairs
        self.roi_hits = 0
        self.full_passes = 0

    def reset(self) -> None:
        self._roi = None

    # ------------------------------------------------------------------ left image
    def left_blobs(self, img: np.ndarray) -> tuple[list[Blob], bool]:
        """Blobs of at least ``min_blob_px`` in the left image, and whether the region of interest sufficed."""
        s = self.settings
        if self._roi is not None and s.roi_margin_px > 0 and _max_outside(img, self._roi) <= s.level:
            x0, y0, x1, y1 = self._roi  # no white pixel outside the region: its threshold is the whole image's
            _, sub = cv2.threshold(img[y0:y1, x0:x1], s.level, 1, cv2.THRESH_BINARY)
            _saturation_guard(cv2.countNonZero(sub), img, "left")
            blobs = _label(sub, x0, y0)
            if not any(_touches_inner_border(b, self._roi, img.shape) for b in blobs):
                self.roi_hits += 1
                return [b for b in blobs if b.area >= s.min_blob_px], True
        if self._mask is None or self._mask.shape != img.shape:
            self._mask = np.empty_like(img)
        _, mask = cv2.threshold(img, s.level, 1, cv2.THRESH_BINARY, dst=self._mask)  # into the kept buffer
        total = cv2.countNonZero(mask)
        _saturation_guard(total, img, "left")
        if self._roi is not None and s.roi_margin_px > 0:
            x0, y0, x1, y1 = self._roi
            sub = mask[y0:y1, x0:x1]
            inside = cv2.countNonZero(sub)
            if total - inside < max(1, s.min_blob_px):
                blobs = _label(sub, x0, y0)
                if not any(_touches_inner_border(b, self._roi, img.shape) for b in blobs):
                    self.roi_hits += 1
                    return [b for b in blobs if b.area >= s.min_blob_px], True
        self.full_passes += 1
        blobs = _label(mask)
        return [b for b in blobs if b.area >= s.min_blob_px], False

    def _remember(self, blob: Blob | None, shape) -> None:
        if blob is None:
            self._roi = None
            return
        m = self.settings.roi_margin_px
        x, y, w, h = blob.bbox
        H, W = shape
        self._roi = (max(0, x - m), max(0, y - m), min(W, x + w + m), min(H, y + h + m))

    # ------------------------------------------------------------------ right image
    def opened(self, img: np.ndarray) -> np.ndarray:
        """``bwareaopen(im2bw(img, threshold), min_blob_px)``: the binary image without its small blobs (8-connected)."""
        s = self.settings
        _, mask = cv2.threshold(img, s.level, 1, cv2.THRESH_BINARY)
        if s.min_blob_px <= 1:
            return mask
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8, ltype=cv2.CV_32S)
        keep = np.zeros(n, np.uint8)
        keep[1:] = stats[1:, cv2.CC_STAT_AREA] >= s.min_blob_px
        return keep[labels]

    def right_strip(self, img: np.ndarray, row: int, margin: int = 64) -> tuple[tuple[float, float] | None, int, bool]:
        """Thesis mode: centroid (0-based) and count of the white pixels in rows ``row +- band`` (0-based) of the
        right image (opened first when ``open_right``), and whether the band ran past the image (MATLAB would
        stop with an index error; the twin clips the band and logs it)."""
        s = self.settings
        lo, hi = row - s.band_rows, row + s.band_rows + 1
        r0, r1 = max(0, lo), min(img.shape[0], hi)
        clipped = lo < 0 or hi > img.shape[0]
        if clipped:
            log.warning("the right band rows %d..%d (1-based) leave the %d-row image: MATLAB's CofG stops here with an "
                        "index error; the twin clips the band", lo + 1, hi, img.shape[0])
        strip = self._opened_band(img, r0, r1, margin) if s.open_right else img[r0:r1] > s.level
        n, sum_x, sum_y = _white_sums(strip)
        if n == 0:
            return None, 0, clipped
        return (sum_x / n, sum_y / n + r0), n, clipped

    def _opened_band(self, img: np.ndarray, r0: int, r1: int, margin: int = 64) -> np.ndarray:
        """Rows r0..r1 of the opened right image, labelling only a window around the band's white pixels: the
        band's rows and its white columns, grown by ``margin``. A component that meets the band and reaches the
        window's edge (inside the image) may be larger than the window shows, so the margin is doubled until
        none does (at worst the whole image): the areas, and so the opening, are the whole image's. When the window
        holds one component (the target, nearly always), the band's white pixels are all its own: the band is kept
        whole or cleared by that component's area, with no labels laid out."""
        s = self.settings
        band = img[r0:r1] > s.level
        if not band.any() or s.min_blob_px <= 1:
            return band
        H, W = img.shape
        cols = np.nonzero(band.any(axis=0))[0]
        c0, c1 = int(cols[0]), int(cols[-1]) + 1
        while True:
            y0, y1, x0, x1 = max(0, r0 - margin), min(H, r1 + margin), max(0, c0 - margin), min(W, c1 + margin)
            _, mask = cv2.threshold(img[y0:y1, x0:x1], s.level, 1, cv2.THRESH_BINARY)
            got = _cc_stats(mask)  # never None: the band's white pixels are in the window
            if got[2] == 2:  # one component: every white pixel of the band is its
                bx, by, _, _, st1, _, _ = got
                left, top, w, h, area = (int(v) for v in st1[1])
                left, top = left + bx, top + by
                if not ((top == 0 and y0 > 0) or (top + h >= y1 - y0 and y1 < H)
                        or (left == 0 and x0 > 0) or (left + w >= x1 - x0 and x1 < W)):
                    return band if area >= s.min_blob_px else np.zeros_like(band)
                margin *= 2
                continue
            n, labels, stats = _components(mask, got)
            in_band = np.unique(labels[r0 - y0:r1 - y0])
            in_band = in_band[in_band > 0]
            st = stats[in_band]
            left, top = st[:, cv2.CC_STAT_LEFT], st[:, cv2.CC_STAT_TOP]
            right, bottom = left + st[:, cv2.CC_STAT_WIDTH], top + st[:, cv2.CC_STAT_HEIGHT]
            cut = (np.any((top == 0) & (y0 > 0)) or np.any((bottom >= y1 - y0) & (y1 < H))
                   or np.any((left == 0) & (x0 > 0)) or np.any((right >= x1 - x0) & (x1 < W)))
            if not cut:
                break
            margin *= 2
        keep = np.zeros(n, bool)
        keep[in_band] = stats[in_band, cv2.CC_STAT_AREA] >= s.min_blob_px
        out = np.zeros_like(band)
        out[:, x0:x1] = keep[labels[r0 - y0:r1 - y0]]
        return out

    def right_blobs(self, img: np.ndarray, left: Blob) -> list[Blob]:
        """Blobs of at least ``min_blob_px`` in the right image that can match ``left`` (rows near its rows)."""
        s = self.settings
        _, y, _, h = left.bbox
        H = img.shape[0]
        y0, y1 = max(0, y - 2 * s.band_rows - 1), min(H, y + h + 2 * s.band_rows + 1)
        _, mask = cv2.threshold(img[y0:y1], s.level, 1, cv2.THRESH_BINARY)
        blobs = _label(mask, 0, y0)
        if any(_touches_inner_border(b, (0, y0, img.shape[1], y1), img.shape) for b in blobs):
            _, full = cv2.threshold(img, s.level, 1, cv2.THRESH_BINARY)
            blobs = _label(full)
        return [b for b in blobs if b.area >= s.min_blob_px]

    # ------------------------------------------------------------------ the pair
    def detect(self, left: np.ndarray, right: np.ndarray) -> Detection:
        left, right = check_pair(left, right)
        s = self.settings
        blobs, used_roi = self.left_blobs(left)
        area = sum(b.area for b in blobs)
        if len(blobs) != 1 or area <= s.min_target_px:
            self._remember(None, left.shape)
            outcome = Outcome.SEVERAL_OBJECTS if len(blobs) > 1 else Outcome.NOT_DETECTED
            return Detection(outcome, tuple(blobs), area, used_roi=used_roi)
        target = blobs[0]
        self._remember(target, left.shape)
        if s.centroid == "weighted":
            target = Blob(target.area, weighted_centroid(left, target), target.bbox)
        cL = self.in_convention(target.centroid)
        row0 = int(np.floor(target.centroid[1] + 0.5))  # band centre: the left row rounded (CofG's Xmatching)
        if s.right_mode == "strip":
            # the window labelled around the band starts half the left blob's height (+16) around it: the right
            # blob is much alike and the band is at its centre row
            c, n, clipped = self.right_strip(right, row0, max(32, target.bbox[3] // 2 + 16))
            if c is None:
                if s.empty_band == "reject":
                    return Detection(Outcome.NOT_IN_RIGHT_BAND, tuple(blobs), area, xL=cL, used_roi=used_roi,
                                     band_clipped=clipped)
                # round(0/0): NaN, and MATLAB goes on with it (A.1 triangulates and filters a NaN point)
                return Detection(Outcome.DETECTED, tuple(blobs), area, (), cL, (float("nan"), float("nan")), 0,
                                 used_roi, clipped)
            return Detection(Outcome.DETECTED, tuple(blobs), area, (), cL, self.in_convention(c), n, used_roi, clipped)
        rblobs = self.right_blobs(right, target)
        if s.right_mode == "epipolar":  # the pipeline chooses among the candidates with the rig
            return Detection(Outcome.DETECTED, tuple(blobs), area, tuple(rblobs), cL, None, 0, used_roi)
        if s.centroid == "weighted":
            rblobs = [Blob(b.area, weighted_centroid(right, b), b.bbox) for b in rblobs]
        near = [b for b in rblobs if abs(b.centroid[1] - target.centroid[1]) <= s.band_rows]
        if not near:
            return Detection(Outcome.NOT_IN_RIGHT_BAND, tuple(blobs), area, tuple(rblobs), cL, used_roi=used_roi)
        if len(near) > 1:
            return Detection(Outcome.SEVERAL_OBJECTS, tuple(blobs), area, tuple(rblobs), cL, used_roi=used_roi)
        return Detection(
            Outcome.DETECTED, tuple(blobs), area, tuple(rblobs), cL, self.in_convention(near[0].centroid), near[0].area, used_roi
        )

    def in_convention(self, c: tuple[float, float]) -> tuple[float, float]:
        """A 0-based sub-pixel centroid in the settings' convention (rounding, pixel origin)."""
        s = self.settings
        x, y = c
        if s.round_centroid:
            # MATLAB's round(mc/mo) on 1-based sums: round half away from zero of the 1-based value
            x1, y1 = np.floor(x + 1 + 0.5), np.floor(y + 1 + 0.5)
            x, y = x1 - 1, y1 - 1
        return (x + s.pixel_origin, y + s.pixel_origin)


def epipolar_distance(F: np.ndarray, xL_ideal: np.ndarray, xR_ideal: np.ndarray) -> np.ndarray:
    """Distance (px) of right points 2xN from the epipolar lines of left points 2xN, ideal pixel coordinates."""
    a = np.vstack([xL_ideal, np.ones(xL_ideal.shape[1])])
    b = np.vstack([xR_ideal, np.ones(xR_ideal.shape[1])])
    lines = F @ a
    return np.abs(np.sum(lines * b, axis=0)) / np.hypot(lines[0], lines[1])
