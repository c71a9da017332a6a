"""Vision room: images and camera models to target positions and filtered relative vectors (no MuJoCo)."""

from vision.errors import CalibrationError, ImageError, SettingsError, VisionError

#: What a user imports, by the module that defines it.
_EXPORTS = {
    "BouguetCamera": "vision.camera",
    "StereoRig": "vision.camera",
    "load_stereo": "vision.calibration",
    "save_mat": "vision.calibration",
    "save_yaml": "vision.calibration",
    "calibrate_pairs": "vision.calibrate",
    "Decision": "vision.pipeline",
    "PipelineSettings": "vision.pipeline",
    "VisualServoing": "vision.pipeline",
    "State": "vision.filters",
    "SmootherSettings": "vision.filters",
    "register_smoother": "vision.filters",
    "PRESETS": "vision.presets",
    "load_preset": "vision.presets",
    "preset": "vision.presets",
    "save_preset": "vision.presets",
    "ProducerActor": "vision.producer",
    "ProducerTiming": "vision.producer",
    "run_on_clock": "vision.producer",
    "FolderSource": "vision.sources",
    "PairCapture": "vision.sources",
    "WebcamSource": "vision.sources",
}

__all__ = sorted([*['CalibrationError', 'ImageError', 'SettingsError', 'VisionError'], *_EXPORTS])


def __getattr__(name: str):
    """The public API, imported on first use (so that ``import vision.<room>`` loads only that room)."""
    import importlib

    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
