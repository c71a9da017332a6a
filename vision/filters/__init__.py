"""Vision room: the filter slot — the thesis's stages and chain, and smoothers beside them (a registry)."""

from vision.filters.base import (
    Filter,
    FilterResult,
    FilterSettings,
    FilterState,
    Smoother,
    SmootherSettings,
    State,
    band_correction,
    in_workspace,
    outlier_gate,
    start_gate,
    step_limit,
    thesis_front,
)
from vision.filters.kalman import KalmanSettings
from vision.filters.one_euro import OneEuroSettings
from vision.filters.registry import SMOOTHERS, register_smoother
from vision.filters.smoothed import SmoothedFilter
from vision.filters.thesis import ThesisFilter

__all__ = [
    "SMOOTHERS", "Filter", "FilterResult", "FilterSettings", "FilterState", "KalmanSettings", "OneEuroSettings",
    "SmoothedFilter", "Smoother",
    "SmootherSettings", "State", "ThesisFilter", "band_correction", "in_workspace", "outlier_gate", "register_smoother",
    "start_gate", "step_limit", "thesis_front",
]
