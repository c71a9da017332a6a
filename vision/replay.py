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

With a pose target (a preset with ``pose``, e.g. ``thesis-pose``; issue 26) the columns are `POSE_COLUMNS`: the
pair's pose state (ok, ambiguous, lost) and the rotation filter's, the cameras that saw the tag, its corners in each
image (x y of the four, in cv2.aruco's order, 0-based pixels), the tag's centre (mm, left camera), the pair's own
rotation as measured (``pair_*``: quaternion w x y z, tag -> left camera, and ZYX Euler degrees — what a user compares
with their ground truth) with its reprojection error (px), the filtered orientation (the same two forms), and the
frame sent (6 fields).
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
POSE_COLUMNS = ["frame", "state", "pose_state", "rotation_state", "cameras", "corners_left", "corners_right",
                "x_mm", "y_mm", "z_mm", "pair_qw", "pair_qx", "pair_qy", "pair_qz", "pair_rx_deg", "pair_ry_deg",
                "pair_rz_deg", "error_px", "qw", "qx", "qy", "qz", "rx_deg", "ry_deg", "rz_deg", "sent_x_mm", "sent_y_mm", "sent_z_mm", "sent_rx_deg", "sent_ry_deg", "sent_rz_deg"]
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


def pose_row(name: str, decision) -> dict:
    """A pose target's pair as a `POSE_COLUMNS` row."""
    from vision.pose import quat_of, zyx_deg

    m = decision.pose
    corners = [" ".join(f"{v:.3f}" for v in c.reshape(-1)) if c is not None else "" for c in m.corners]
    t = m.pose.t if m.pose.t is not None else (None,) * 3
    pq = quat_of(m.pose.R) if m.pose.R is not None else None
    pair = (*pq, *zyx_deg(pq)) if pq is not None else (None,) * 7
    q = m.q_filtered if m.q_filtered is not None else (None,) * 4
    e = zyx_deg(m.q_filtered) if m.q_filtered is not None else (None,) * 3
    sent = decision.send if decision.send is not None else (None,) * 6
    values = [name, THESIS_STATE_TEXT[decision.state], m.pose.state, m.rotation_state, m.pose.cameras, *corners,
              *t, *pair, m.pose.error_px if m.pose.R is not None else None, *q, *e, *sent]
    text = ("frame", "state", "pose_state", "rotation_state", "cameras", "corners_left", "corners_right")
    return {k: (v if k in text else _fmt(v)) for k, v in zip(POSE_COLUMNS, values)}


def frame_row(name: str, vs: VisualServoing, decision) -> dict:
    if decision.pose is not None:
        return pose_row(name, decision)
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
        w = csv.DictWriter(fh, fieldnames=POSE_COLUMNS if rows and "pose_state" in rows[0] else COLUMNS)
        w.writeheader()
        w.writerows(rows)

