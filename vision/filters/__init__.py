"""Vision room: the filter slot — the thesis's stages and chain, and smoothers beside them (a registry)."""

from vision.filters.base import (
    Filter,
    FilterResult,
    FilterSettings,
    FilterState,
    Smoother,
    State,
    band_correction,
    in_workspace,
    outlier_gate,
    start_gate,
    step_limit,
    thesis_front,
)
from vision.filters.registry import SMOOTHERS, register_smoother
from vision.filters.smoothed import SmoothedFilter, SmootherSettings
from vision.filters.thesis import ThesisFilter

__all__ = [
    "SMOOTHERS", "Filter", "FilterResult", "FilterSettings", "FilterState", "SmoothedFilter", "Smoother",
    "SmootherSettings", "State", "ThesisFilter", "band_correction", "in_workspace", "outlier_gate", "register_smoother",
    "start_gate", "step_limit", "thesis_front",
]
