"""Vision room: frame sources that need no MuJoCo — a folder of recorded pairs and OpenCV webcams."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Protocol

import cv2
import numpy as np

from vision.detect import check_pair
from vision.errors import ImageError, VisionError

log = logging.getLogger(__name__)

IMAGE_SUFFIXES = (".png", ".bmp", ".tif", ".tiff", ".jpg", ".jpeg", ".pgm")


@dataclass(frozen=True)
class FramePair:
    left: np.ndarray
    right: np.ndarray
    t_left: float | None = None  # capture times (s) when the source knows them
    t_right: float | None = None
    name: str = ""


class StereoSource(Protocol):
    """Pairs of images taken together (a folder, two webcams)."""

    def read(self) -> FramePair | None:
        """The next pair, or None at the end."""

    def close(self) -> None: ...


class FolderSource:
    """Pairs from ``DIR/left/NAME`` and ``DIR/right/NAME`` (same file names), read in name order, as grayscale."""

    def __init__(self, folder: Path | str):
        self.folder = Path(folder)
        left, right = self.folder / "left", self.folder / "right"
        if not left.is_dir() or not right.is_dir():
            raise VisionError(f"{self.folder} must hold the subfolders left/ and right/ with image pairs of the same names")
        names_l = sorted(p.name for p in left.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        names_r = sorted(p.name for p in right.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if names_l != names_r:
            only = sorted(set(names_l) ^ set(names_r))[:5]
            raise VisionError(f"left/ and right/ in {self.folder} do not pair up; unmatched: {', '.join(only)}")
        if not names_l:
            raise VisionError(f"no images ({', '.join(IMAGE_SUFFIXES)}) in {left}")
        self.names = names_l
        self._i = 0

    def __len__(self) -> int:
        return len(self.names)

    def image_size(self) -> tuple[int, int]:
        """(width, height) of the first left image."""
        path = self.folder / "left" / self.names[0]
        img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise ImageError(f"cannot decode {path} as an image")
        return img.shape[1], img.shape[0]

    def read(self) -> FramePair | None:
        if self._i >= len(self.names):
            return None
        name = self.names[self._i]
        self._i += 1
        imgs = []
        for side in ("left", "right"):
            path = self.folder / side / name
            img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
            if img is None:
                raise ImageError(f"cannot decode {path} as an image")
            imgs.append(img)
        left, right = check_pair(*imgs)
        return FramePair(left, right, name=name)

    def __iter__(self) -> Iterator[FramePair]:
        while (pair := self.read()) is not None:
            yield pair

    def close(self) -> None:
        pass


class WebcamSource:
    """Two OpenCV webcams configured like the thesis (A.2): grayscale, 1280 x 960, brightness 53, contrast 57.

    Capture is sequential, left then right, as in the thesis. Brightness and contrast are set where the
    driver accepts them (their scale is the driver's); a refusal is logged, not fatal.
    """

    def __init__(self, left: int | str = 0, right: int | str = 1, width: int = 1280, height: int = 960,
                 brightness: float | None = 53, contrast: float | None = 57):
        self.caps = []
        for name, dev in (("left", left), ("right", right)):
            cap = cv2.VideoCapture(dev)
            if not cap.isOpened():
                self.close()
                raise VisionError(f"cannot open the {name} camera {dev!r}")
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, width)
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
            for prop, value, what in ((cv2.CAP_PROP_BRIGHTNESS, brightness, "brightness"),
                                      (cv2.CAP_PROP_CONTRAST, contrast, "contrast")):
                if value is not None and not cap.set(prop, value):
                    log.warning("%s camera: the driver refused %s = %s", name, what, value)
            self.caps.append(cap)

    def read(self) -> FramePair | None:
        imgs = []
        for cap, name in zip(self.caps, ("left", "right")):
            ok, frame = cap.read()
            if not ok:
                return None
            imgs.append(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame)
        return FramePair(*check_pair(*imgs))

    def close(self) -> None:
        for cap in self.caps:
            cap.release()
        self.caps = []


class StereoCapture(Protocol):
    """What the producer actor captures from: the left image at time t, then the right one at t' (s, on the
    producer's clock); None when there are no more images. Rendered cameras (`twin.world.cameras`) take
    each at its own time; `PairCapture` serves the pairs of a `StereoSource`."""

    def left(self, t: float) -> np.ndarray | None: ...

    def right(self, t: float) -> np.ndarray | None: ...


class PairCapture:
    """A `StereoCapture` over a `StereoSource`: ``left`` reads the next pair, ``right`` returns its right image.

    ``names`` records each pair's name (a folder's file names) in order."""

    def __init__(self, source: StereoSource):
        self.source = source
        self._pair: FramePair | None = None
        self.names: list[str] = []

    def left(self, t: float) -> np.ndarray | None:
        self._pair = self.source.read()
        if self._pair is None:
            return None
        self.names.append(self._pair.name)
        return self._pair.left

    def right(self, t: float) -> np.ndarray | None:
        return None if self._pair is None else self._pair.right
