"""Vision room: `VisualServoing`, a frame pair in and a decision out (the MATLAB main loop, appendix A.1).

It neither reads cameras nor writes files: a frame source feeds it and the caller sends the vector (or
nothing, when the decision's ``send`` is None, as the thesis does while waiting for the start).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np

from vision.camera import StereoRig
from vision.detect import (
    Detection,
    Detector,
    Outcome,
    epipolar_distance,
)
from vision.errors import CalibrationError
from vision.filters import (
    State,
    SmoothedFilter,
    ThesisFilter,
)
from vision.pose import PoseResult, PoseStage
from vision.presets import preset
from vision.settings import MAX_ITERATIONS, PipelineSettings  # noqa: F401 (MAX_ITERATIONS: this module's name for it too)
from vision.triangulate import triangulate

log = logging.getLogger(__name__)


#: How the thesis's MATLAB prints each state (A.1's disp); "several objects" is its "Target not detected".
THESIS_STATE_TEXT = {
    State.NOT_DETECTED: "Target not detected",
    State.SEVERAL_OBJECTS: "Target not detected",
    State.WAITING_FOR_START: "Take target to the initial point",
    State.INITIALISING: "Initialization",
    State.TRIANGULATING: "Triangulating",
    State.OUT_OF_WORKSPACE: "Target out of workspace",
    State.MARKER_LOST: "Marker lost: the robot holds",
}


@dataclass(frozen=True)
class Decision:
    state: State
    send: np.ndarray | None  # relative vector (mm) to send, or None when nothing is sent
    detection: Detection
    raw_mm: np.ndarray | None = None  # triangulated position before the filters (left-camera frame)
    filtered_mm: np.ndarray | None = None
    step_scaled: bool = False  # the step limiter acted
    pixels: tuple | None = None  # (xL, xR) as triangulated (the preset's convention, skew compensation applied)
    pose: "PoseResult | None" = None  # the pose target's corners, pair pose and filtered orientation (vision.pose)


class VisualServoing:
    """The producer's decision per stereo pair."""

    def __init__(self, rig: StereoRig, settings: PipelineSettings | str = "thesis"):
        if isinstance(settings, str):
            settings = preset(settings)
        self.rig = rig
        self.settings = settings
        self.detector = Detector(settings.detection)
        self.filter = (ThesisFilter(settings.filters) if settings.smoother is None
                       else SmoothedFilter(settings.filters, settings.smoother))
        self._F = None
        self._last_left: tuple[float, np.ndarray] | None = None
        self._size_ok: tuple | None = None  # the image shapes last checked against the calibration
        self.pose = PoseStage(rig, settings.pose) if settings.pose is not None else None
        self._moving = False  # the pose target: the movement has started (the first TRIANGULATING pair)

    @property
    def nan_flows(self) -> bool:
        """A NaN point goes on into the filters, as MATLAB lets it (the thesis's empty right band)."""
        d = self.settings.detection
        return d.right_mode == "strip" and d.empty_band == "nan"

    def reset(self) -> None:
        self._last_left = None
        self._moving = False
        if self.pose is not None:
            self.pose.reset()
        self.detector.reset()
        self.filter.reset()

    def _check_size(self, left: np.ndarray, right: np.ndarray) -> None:
        """Images of the size the rig was calibrated at (when the calibration says it), or `CalibrationError`:
        a calibration used at another size triangulates metres wrong."""
        shapes = (left.shape[:2], right.shape[:2])
        if shapes == self._size_ok:
            return
        for cam, img, side in ((self.rig.left, left, "left"), (self.rig.right, right, "right")):
            if cam.image_size is not None and tuple(cam.image_size) != (img.shape[1], img.shape[0]):
                w, h = cam.image_size
                raise CalibrationError(f"the {side} image is {img.shape[1]}x{img.shape[0]} px but the calibration was "
                                       f"made at {w}x{h}: calibrate at this size (twin calibrate --width "
                                       f"{img.shape[1]}) or capture at {w}x{h}")
        self._size_ok = shapes

    def step(self, left: np.ndarray, right: np.ndarray, robot_mm: np.ndarray | None = None,
             t: float | None = None) -> Decision:
        """One pair. ``robot_mm``: where the robot is expected to be (absolute-target mode only); ``t``: the
        left image's time (s), used by the skew compensation."""
        self._check_size(left, right)
        if self.pose is not None:
            return self._pose_step(left, right, robot_mm, t)
        det = self.detector.detect(left, right)
        if det.outcome is Outcome.DETECTED and self.settings.detection.right_mode == "epipolar":
            det = self._epipolar_match(det)
        if det.outcome is Outcome.SEVERAL_OBJECTS:
            return Decision(State.SEVERAL_OBJECTS, np.zeros(3), det)
        if det.outcome is not Outcome.DETECTED:
            return Decision(State.NOT_DETECTED, np.zeros(3), det)
        # centroids go to the model in the preset's convention (the thesis feeds MATLAB's 1-based ones)
        xL = np.array(det.xL, dtype=float).reshape(2, 1)
        xR = np.array(det.xR, dtype=float).reshape(2, 1)
        if self.settings.skew_compensation_s > 0 and t is not None:
            if self._last_left is not None and 0 < t - self._last_left[0] < 1.0:
                velocity = (xL - self._last_left[1]) / (t - self._last_left[0])
                self._last_left = (t, xL.copy())
                xL = xL + velocity * self.settings.skew_compensation_s
            else:
                self._last_left = (t, xL.copy())
        raw = triangulate(self.rig, xL, xR, self.settings.triangulation, self.settings.iterations)[:, 0]
        pixels = (tuple(xL[:, 0]), tuple(xR[:, 0]))
        if not np.all(np.isfinite(raw)) and not self.nan_flows:
            return Decision(State.NOT_DETECTED, np.zeros(3), det, raw, pixels=pixels)
        res = self.filter.step(raw, robot_mm if self.settings.absolute else None)
        return Decision(res.state, res.send, det, raw, res.v_filtered, res.step_scaled, pixels)

    def _pose_step(self, left, right, robot_mm, t) -> Decision:
        """The pose target's pair: its position through the filters, its rotation through `vision.pose`."""
        m = self.pose.measure(left, right, t)
        det = Detection(Outcome.DETECTED if m.pose.state != "lost" else Outcome.NOT_DETECTED)
        if m.pose.state == "lost":
            return Decision(State.MARKER_LOST, np.zeros(6), det, pose=m)
        raw = np.asarray(m.pose.t, dtype=float)
        res = self.filter.step(raw, robot_mm if self.settings.absolute else None)
        sending = res.state is State.TRIANGULATING
        self._moving = self._moving or sending
        if res.send is None:
            self.pose.turn(m.q_filtered, False, False)
            return Decision(res.state, None, det, raw, res.v_filtered, res.step_scaled, pose=m)
        rot = self.pose.turn(m.q_filtered, self._moving, sending and m.rotation_state != "held")
        send = np.concatenate([np.asarray(res.send, dtype=float), rot])
        return Decision(res.state, send, det, raw, res.v_filtered, res.step_scaled, pose=m)

    def _epipolar_match(self, det: Detection) -> Detection:
        rig = self.rig
        if self._F is None:
            R, T = rig.R, np.array(rig.T)
            Tx = np.array([[0, -T[2], T[1]], [T[2], 0, -T[0]], [-T[1], T[0], 0]])
            self._F = np.linalg.inv(rig.right.K).T @ (Tx @ R) @ np.linalg.inv(rig.left.K)
        if not det.right_blobs:
            return replace(det, outcome=Outcome.NOT_IN_RIGHT_BAND)
        o = self.settings.detection.pixel_origin
        xl = np.array(det.xL, dtype=float).reshape(2, 1) - o
        xr = np.array([b.centroid for b in det.right_blobs], dtype=float).T
        ideal = lambda cam, x: (cam.K @ np.vstack([cam.normalize(x), np.ones(x.shape[1])]))[:2]  # noqa: E731
        d = epipolar_distance(self._F, ideal(rig.left, xl), ideal(rig.right, xr))
        ok = np.nonzero(d <= self.settings.detection.band_rows)[0]
        if ok.size == 0:
            return replace(det, outcome=Outcome.NOT_IN_RIGHT_BAND)
        if ok.size > 1:
            return replace(det, outcome=Outcome.SEVERAL_OBJECTS)
        b = det.right_blobs[int(ok[0])]
        return replace(det, xR=self.detector.in_convention(b.centroid), right_area=b.area)
