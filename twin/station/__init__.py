"""Twin room, the station (no MuJoCo): optics, lenses, image formation, ground truth, scene configuration, operator."""

from twin.station.config import CAMERA_NAMES, Distractor, SceneConfig
from twin.station.lens import CaptureSettings, LensModel
from twin.station.operator import Operator, OperatorSettings
from twin.station.optics import C270Optics
from twin.station.truth import lens_camera, sphere_image_centroid, stereo_truth

__all__ = [
    "CAMERA_NAMES", "C270Optics", "CaptureSettings", "Distractor", "LensModel", "Operator", "OperatorSettings",
    "SceneConfig", "lens_camera", "sphere_image_centroid", "stereo_truth",
]
