"""Vision room: the pipeline over recorded stereo frames, one CSV row per frame (what `twin vision` writes).

The columns (issue 12) are what the thesis's MATLAB has in its workspace after each frame::

    frame,state,n_left,area_left,left_x,left_y,right_x,right_y,x_mm,y_mm,z_mm,
    sent_x_mm,sent_y_mm,sent_z_mm,vabsold_x_mm,vabsold_y_mm,vabsold_z_mm

``state`` as A.1 prints it (`vision.pipeline.THESIS_STATE_TEXT`); ``n_left`` the objects left in the opened
left image (``bwlabel``) and ``area_left`` their pixels (``mo``); the centroids in the thesis's 1-based pixels
(the left one over every white pixel of the opened image, as ``CofG(1, I1b)`` computes it even when the pair
is refused; the right one only when it was computed); the triangulated point; the vector sent (empty when
nothing is sent); ``VabsOld`` after every frame, as MATLAB's workspace holds it (the initial point before the
filter first ran, the last value while the target is lost; ``nan`` where MATLAB would hold NaN; empty only for a
filter that keeps no ``VabsOld``).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from vision.camera import StereoRig
from vision.detect import Detection
from vision.filters import State
from vision.pipeline import THESIS_STATE_TEXT, PipelineSettings, VisualServoing

COLUMNS = ["frame", "state", "n_left", "area_left", "left_x", "left_y", "right_x", "right_y", "x_mm", "y_mm", "z_mm",
           "sent_x_mm", "sent_y_mm", "sent_z_mm", "vabsold_x_mm", "vabsold_y_mm", "vabsold_z_mm"]
#: The states in which the filter ran (MATLAB's ``Empezar >= 1`` block).
FILTERED = (State.INITIALISING, State.TRIANGULATING, State.OUT_OF_WORKSPACE)


def _round_half_away(x: float) -> float:
    return x if math.isnan(x) else float(math.floor(x + 0.5) if x >= 0 else -math.floor(-x + 0.5))


def left_centroid_all(det: Detection, origin: int = 1) -> tuple[float, float]:
    """``CofG(1, I1b)``: the rounded centroid of every white pixel left in the opened image (NaN when none).

    From the blobs' integer moments (area x centroid, which are whole numbers), so the division is MATLAB's."""
    mo = sum(b.area for b in det.left_blobs)
    if mo == 0:
        return (math.nan, math.nan)
    sx = sum(round(b.area * b.centroid[0]) for b in det.left_blobs)  # sum of 0-based columns, exact
    sy = sum(round(b.area * b.centroid[1]) for b in det.left_blobs)
    return (_round_half_away((sx + mo * origin) / mo), _round_half_away((sy + mo * origin) / mo))


def _fmt(v) -> str:
    if v is None:
        return ""
    v = float(v)
    return "nan" if math.isnan(v) else repr(v)


def frame_row(name: str, vs: VisualServoing, decision) -> dict:
    det = decision.detection
    origin = vs.settings.detection.pixel_origin
    lx, ly = (left_centroid_all(det, origin) if vs.settings.detection.round_centroid
              else det.xL if det.xL is not None else (None, None))
    rx, ry = det.xR if det.xR is not None else (None, None)
    raw = decision.raw_mm if decision.raw_mm is not None else (None, None, None)
    sent = decision.send if decision.send is not None else (None, None, None)
    v_old = getattr(vs.filter, "v_old", None)  # MATLAB's VabsOld holds a value after every frame
    old = tuple(v_old) if v_old is not None else (None, None, None)
    values = [name, THESIS_STATE_TEXT[decision.state], len(det.left_blobs), det.left_area, lx, ly, rx, ry, *raw, *sent,
              *old]
    return {k: (v if k in ("frame", "state", "n_left", "area_left") else _fmt(v)) for k, v in zip(COLUMNS, values)}


def replay(source, rig: StereoRig, settings: PipelineSettings, period_s: float = 0.2) -> list[dict]:
    """The pipeline over a `vision.sources.StereoSource` (a folder: in name order); one row per pair.

    ``period_s`` is the frames' spacing for the skew compensation of the presets that use it."""
    vs = None
    rows = []
    for k, pair in enumerate(source):
        if vs is None:
            from vision.presets import at_width

            vs = VisualServoing(rig, at_width(settings, pair.left.shape[1]))
        decision = vs.step(pair.left, pair.right, t=k * period_s)
        rows.append(frame_row(pair.name or f"{k:06d}", vs, decision))
    return rows


def write_csv(path: Path | str, rows: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)

