"""Vision room: the registry of smoothers for the filter slot — a name to a class following `Smoother` and the
settings class it is built from.

A new smoother is a class with ``__init__(settings, p0)`` and ``update(z) -> estimate`` and a frozen dataclass of
its settings (a `SmootherSettings` subclass whose ``kind`` is the name), registered together; a settings file's
``[smoother] kind = "name"`` then reads that class (see ``examples/04_new_smoother.py``).
"""

from __future__ import annotations

from vision.filters.base import SmootherSettings
from vision.filters.kalman import KalmanSettings, KalmanSmoother
from vision.filters.one_euro import OneEuroSettings, OneEuroSmoother

SMOOTHERS: dict[str, type] = {}


def register_smoother(name: str, cls: type, settings: type) -> None:
    """Make ``cls`` the smoother of ``settings`` (a `SmootherSettings` subclass whose ``kind`` is ``name``)."""
    if not (isinstance(name, str) and name):
        raise ValueError("a smoother's name is a non-empty string")
    if not (isinstance(settings, type) and issubclass(settings, SmootherSettings) and settings.kind == name):
        raise ValueError(f"a smoother's settings are a SmootherSettings subclass whose kind is {name!r}")
    SMOOTHERS[name] = cls
    SmootherSettings.KINDS[name] = settings


register_smoother("kalman", KalmanSmoother, KalmanSettings)
register_smoother("one-euro", OneEuroSmoother, OneEuroSettings)
