"""Twin room: vision presets as TOML files — what `twin run --vision-preset FILE` loads.

Layout (every key optional; defaults are the thesis's)::

    base = "thesis"            # or "subpixel": the preset the file starts from
    triangulation = "midpoint" # midpoint, dlt, optimal
    iterations = 20
    [detection]                # threshold, min_blob_px, min_target_px, band_rows, round_centroid,
                               # pixel_origin, right_mode, roi_margin_px, centroid
    [filters]                  # start_radius_mm, max_step_mm, window, outlier_abs_x_mm, ...
"""

from __future__ import annotations

import dataclasses
from dataclasses import replace
from pathlib import Path

from twin.errors import ConfigError, read_toml, unknown_name
from vision.detect import DetectionSettings
from vision.errors import VisionError
from vision.filters import FilterSettings, SmootherSettings
from vision.pipeline import PRESETS, PipelineSettings


def _table(cls, base, values: dict, where: str):
    names = {f.name for f in dataclasses.fields(cls)}
    extra = sorted(set(values) - names)
    if extra:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(extra)}; valid are {', '.join(sorted(names))}")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    return replace(base, **values)


def load_preset(path: Path | str) -> PipelineSettings:
    p = Path(path)
    data = read_toml(p, "vision preset")
    allowed = {"base", "triangulation", "iterations", "detection", "filters", "smoother", "absolute",
               "skew_compensation_s"}
    extra = sorted(set(data) - allowed)
    if extra:
        raise ConfigError(f"{p}: unknown key(s) {', '.join(extra)}; valid are {', '.join(sorted(allowed))}")
    base_name = data.get("base", "thesis")
    if base_name not in PRESETS:
        raise unknown_name("base preset", base_name, PRESETS)
    base = PRESETS[base_name]
    try:
        return PipelineSettings(
            detection=_table(DetectionSettings, base.detection, data.get("detection", {}), f"{p} [detection]"),
            filters=_table(FilterSettings, base.filters, data.get("filters", {}), f"{p} [filters]"),
            triangulation=data.get("triangulation", base.triangulation),
            iterations=int(data.get("iterations", base.iterations)),
            smoother=(None if "smoother" not in data and base.smoother is None else _table(
                SmootherSettings, base.smoother or SmootherSettings(), data.get("smoother", {}), f"{p} [smoother]")),
            absolute=bool(data.get("absolute", base.absolute)),
            skew_compensation_s=float(data.get("skew_compensation_s", base.skew_compensation_s)),
        )
    except VisionError as exc:
        raise ConfigError(f"{p}: {exc}") from exc


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def save_preset(path: Path | str, settings: PipelineSettings, comment: str = "") -> None:
    lines = [f"# {line}" for line in comment.splitlines()] if comment else []
    lines += [f"triangulation = {_toml_value(settings.triangulation)}", f"iterations = {settings.iterations}",
              f"absolute = {_toml_value(settings.absolute)}", f"skew_compensation_s = {settings.skew_compensation_s!r}",
              "", "[detection]"]
    lines += [f"{f.name} = {_toml_value(getattr(settings.detection, f.name))}" for f in dataclasses.fields(DetectionSettings)]
    lines += ["", "[filters]"]
    lines += [f"{f.name} = {_toml_value(getattr(settings.filters, f.name))}" for f in dataclasses.fields(FilterSettings)]
    if settings.smoother is not None:
        lines += ["", "[smoother]"]
        lines += [f"{f.name} = {_toml_value(getattr(settings.smoother, f.name))}" for f in dataclasses.fields(SmootherSettings)]
    Path(path).write_text("\n".join(lines) + "\n")
