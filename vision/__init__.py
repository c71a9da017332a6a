"""Vision room: images and camera models to target positions and filtered relative vectors (no MuJoCo)."""

import lazy_loader

from vision.errors import CalibrationError, ImageError, SettingsError, VisionError

#: What a user imports, by the module that defines it, imported on first use (lazy-loader: so that
#: ``import vision.<room>`` loads only that room)
__getattr__, __dir__, _lazy_all = lazy_loader.attach(
    __name__,
    submod_attrs={
        "camera": ["BouguetCamera", "StereoRig"],
        "calibration": ["load_stereo", "save_mat", "save_yaml"],
        "calibrate": ["calibrate_pairs"],
        "pipeline": ["Decision", "PipelineSettings", "VisualServoing"],
        "filters": ["State", "SmootherSettings", "register_smoother"],
        "presets": ["PRESETS", "load_preset", "preset", "save_preset"],
        "producer": ["ProducerActor", "ProducerTiming", "run_on_clock"],
        "sources": ["FolderSource", "PairCapture", "WebcamSource"],
    },
)
__all__ = sorted([*['CalibrationError', 'ImageError', 'SettingsError', 'VisionError'], *_lazy_all])
