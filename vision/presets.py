"""Vision room: named vision presets and preset files (TOML) — what `twin run --vision-preset` and a user's own
vision program on real webcams load, with no MuJoCo.

A preset file (every key optional; defaults are its ``base``, which defaults to the thesis's)::

    base = "thesis"            # a named preset the file starts from: thesis, subpixel, kalman, one-euro,
                               # kalman-absolute
    triangulation = "midpoint" # midpoint, dlt, optimal
    iterations = 20
    absolute = false
    skew_compensation_s = 0.0
    [detection]                # threshold, min_blob_px, min_target_px, band_rows, round_centroid,
                               # pixel_origin, right_mode, roi_margin_px, centroid
    [filters]                  # start_radius_mm, max_step_mm, window, outlier_abs_x_mm, ...
    [smoother]                 # kind (a registered smoother: kalman, one-euro) and its own settings
"""

from __future__ import annotations

import difflib
from dataclasses import replace
from pathlib import Path

from vision.config import dumps_toml, from_dict, read_toml, to_dict
from vision.detect import DetectionSettings
from vision.errors import SettingsError
from vision.filters import KalmanSettings, OneEuroSettings
from vision.pose import PoseTargetSettings
from vision.settings import PipelineSettings

#: Named presets. ``thesis``: the MATLAB program as written (appendix A: both images opened, an empty right band
#: a NaN that flows on, frames of 5 significant digits); the others write exact frames. ``subpixel``: the same filters with sub-pixel,
#: 0-based grey-level centroids, the right blob matched along the calibrated rig's true epipolar line
#: (within 4 px) instead of the rows band, and the optimal triangulation.
#: the thesis's MATLAB as printed
THESIS = PipelineSettings()
#: sub-pixel, 0-based grey-level centroids, the right blob on the calibrated rig's epipolar line (within 4 px),
#: the optimal triangulation, exact frames: what every preset beyond the thesis's detects with
SUBPIXEL = PipelineSettings(
    detection=DetectionSettings(round_centroid=False, pixel_origin=0, right_mode="epipolar", centroid="weighted"),
    triangulation="optimal", iterations=50, frame_digits=0)
#: the sub-pixel detection with a Kalman filter in the band's slot and the capture skew compensated
KALMAN = replace(SUBPIXEL, smoother=KalmanSettings(), skew_compensation_s=0.071)

PRESETS: dict[str, PipelineSettings] = {
    "thesis": THESIS,
    "subpixel": SUBPIXEL,
    "kalman": KALMAN,
    "one-euro": replace(KALMAN, smoother=OneEuroSettings()),
    "kalman-absolute": replace(KALMAN, absolute=True, skew_compensation_s=0.071),
    # the pose target (issue 26): the thesis's filters for the position, the rotation on SO(3); frames X:Y:Z:RX:RY:RZ
    "thesis-pose": replace(THESIS, pose=PoseTargetSettings()),
}


def preset(name: str) -> PipelineSettings:
    """A named preset, or a `SettingsError` listing the names and suggesting the closest."""
    if name not in PRESETS:
        close = difflib.get_close_matches(name, PRESETS, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise SettingsError(f"unknown vision preset {name!r}: valid are {', '.join(sorted(PRESETS))}{hint}")
    return PRESETS[name]


def load_preset(path: Path | str) -> PipelineSettings:
    """A preset file (see the module docstring); every problem is a `SettingsError` naming the file."""
    p = Path(path)
    data = dict(read_toml(p, "vision preset"))
    base_name = data.pop("base", "thesis")
    try:
        base = preset(str(base_name))
    except SettingsError as exc:
        raise SettingsError(f"{p}: base: {exc}") from exc
    return from_dict(PipelineSettings, data, str(p), base=base)


def resolve(value: "str | PipelineSettings") -> PipelineSettings:
    """Settings from a value, a preset name or a preset file (``*.toml``)."""
    if isinstance(value, PipelineSettings):
        return value
    if isinstance(value, str) and value.lower().endswith(".toml"):
        return load_preset(value)
    return preset(str(value))


def at_width(settings: PipelineSettings, width_px: int) -> PipelineSettings:
    """The preset with its pixel constants scaled for images ``width_px`` wide instead of the thesis's 1280.

    The thesis's areas (2000 and 4000 px) and band (4 rows) are defined at 1280 x 960: at another width W
    the areas scale with (W / 1280)^2 and the band with W / 1280, so that a reduced-resolution run makes
    the same decisions as the full one.
    """
    from dataclasses import replace

    k = width_px / 1280.0
    if k == 1.0:
        return settings
    d = settings.detection
    return replace(settings, detection=replace(
        d, min_blob_px=int(round(d.min_blob_px * k * k)), min_target_px=int(round(d.min_target_px * k * k)),
        band_rows=max(1, int(round(d.band_rows * k))), roi_margin_px=max(8, int(round(d.roi_margin_px * k)))))


def save_preset(path: Path | str, settings: PipelineSettings, comment: str = "") -> None:
    """Write ``settings`` as a preset file that `load_preset` reads back to the same value."""
    Path(path).write_text(dumps_toml(to_dict(settings), comment))
