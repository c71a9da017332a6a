"""The recording's 3D view starts framed on the cell (issue 37): the arc's cameras and the robot inside the view,
filling a good part of it, not a few percent of the picture."""

from __future__ import annotations

import math

import numpy as np

from twin.experiment.rrd_writer import blueprint, framing
from twin.station.config import SceneConfig


def _cell_points(cfg):
    return [cfg.T_world_camL.translation, cfg.T_world_camR.translation, (0.0, 0.0, 0.0), (0.0, 0.0, 0.8)]


def _angles(eye, points):
    axis = np.subtract(eye["look_target"], eye["position"])
    axis /= np.linalg.norm(axis)
    out = []
    for p in points:
        v = np.subtract(p, eye["position"])
        out.append(math.degrees(math.acos(np.clip(v @ axis / np.linalg.norm(v), -1, 1))))
    return out


def test_the_eye_sees_the_cameras_and_the_robot_of_the_thesis_station_and_of_one_over_the_robot():
    for cfg in (SceneConfig(), SceneConfig(station_offset_mm=(0.0, 0.0, 0.0))):
        pts = _cell_points(cfg)
        eye = framing(pts)
        angles = _angles(eye, pts)
        assert max(angles) < 28.0, angles  # inside a 60-degree view
        assert max(angles) > 12.0, angles  # and not lost in the middle of it
        assert eye["position"][2] > max(p[2] for p in pts) - 0.5  # from above the floor, looking at the cell


def test_the_blueprint_takes_the_eye():
    import rerun.blueprint as rrb

    eye = framing(_cell_points(SceneConfig()))
    bp = blueprint(rrb, eye)
    assert bp is not None and blueprint(rrb, None) is not None
