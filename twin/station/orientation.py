"""Twin room (station, no MuJoCo): how the operator turns the pose target (issue 26) — the tag's rotation over
time, ``R(t)`` (tag -> left camera, OpenCV axes), by name, and when a hand covers part of it.

The tag's frame: x right and y up in the printed image, z out of its face. Held face-on under the arc, its face
looks up at the cameras: ``R = Rx(180 deg)`` (tag z along the camera's -z, tag y along the camera's -y, up in the
image). A hand holds a plate tilted toward itself; the motions start from ``BASE_TILT_DEG`` about the camera's x
axis (the face turned toward +y, the operator's side) unless named face-on. Every motion holds its start until
``START_S`` (the thesis-demo path reaches the initial point and waits there until 5 s), then turns smoothly.

- ``tilted``: held still at the base tilt (the default of a tag scenario without rotation).
- ``wobble``: a hand's slow turn about all three axes at once (+-15, +-12, +-25 deg, periods 9, 13, 17 s).
- ``rotate-axes``: about the camera's x, then y, then z, one at a time: out to +20 deg and back in 8 s each.
- ``face-on``: level (no tilt), turning slowly about the optical axis (+-30 deg, 20 s): this rig's worst case for
  a planar marker (the two IPPE solutions fit about equally).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from scipy.spatial.transform import Rotation

from twin.errors import unknown_name

#: The tag held level under the arc, its face toward the cameras (tag -> left camera).
FACE_UP = Rotation.from_euler("x", 180.0, degrees=True)
BASE_TILT_DEG = 25.0
START_S = 5.0


def _ease(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (s * (6.0 * s - 15.0) + 10.0)


def _base(tilt_deg: float) -> Rotation:
    # the tilt about the camera's x axis (applied in the camera frame, after facing up)
    return Rotation.from_euler("x", -tilt_deg, degrees=True) * FACE_UP


def tilted(t: float) -> Rotation:
    return _base(BASE_TILT_DEG)


def wobble(t: float) -> Rotation:
    u = max(0.0, t - START_S)
    ramp = _ease(u / 3.0)
    angles = ramp * np.array([15.0 * math.sin(2 * math.pi * u / 9.0), 12.0 * math.sin(2 * math.pi * u / 13.0),
                              25.0 * math.sin(2 * math.pi * u / 17.0)])
    return Rotation.from_rotvec(np.radians(angles)) * _base(BASE_TILT_DEG)


def rotate_axes(t: float) -> Rotation:
    u = max(0.0, t - START_S)
    k = min(int(u // 8.0), 3)
    tau = u - 8.0 * k
    angle = 20.0 * math.sin(math.pi * _ease(tau / 8.0)) if k < 3 else 0.0  # out and back, C1 at the ends
    axis = np.eye(3)[k] if k < 3 else np.zeros(3)
    return Rotation.from_rotvec(np.radians(angle) * axis) * _base(BASE_TILT_DEG)


def face_on(t: float) -> Rotation:
    u = max(0.0, t - START_S)
    angle = 30.0 * _ease(u / 3.0) * math.sin(2 * math.pi * u / 20.0)
    return Rotation.from_euler("z", angle, degrees=True) * FACE_UP


ORIENTATIONS: dict[str, Callable[[float], Rotation]] = {
    "tilted": tilted, "wobble": wobble, "rotate-axes": rotate_axes, "face-on": face_on,
}


def orientation(name: str) -> Callable[[float], Rotation]:
    if name not in ORIENTATIONS:
        raise unknown_name("operator orientation", name, list(ORIENTATIONS))
    return ORIENTATIONS[name]


def occluder_pose(R_tag: Rotation, p_tag_m: np.ndarray, size_mm: float, gap_m: float = 0.03):
    """Where the covering hand is (its centre, left-camera frame, m, and its rotation): over the tag's top-right
    corner, ``gap_m`` in front of its face, so that the corner is hidden from both cameras."""
    corner = np.array([size_mm / 2000.0, size_mm / 2000.0, gap_m])
    return p_tag_m + R_tag.apply(corner), R_tag.as_matrix()
