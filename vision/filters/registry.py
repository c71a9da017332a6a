"""Vision room: the registry of smoothers for the filter slot — a name to a class following `Smoother`.

A new smoother is a class with ``__init__(settings, p0)`` and ``update(z) -> estimate``, registered under
a name that `SmootherSettings.kind` then accepts (see ``examples/04_new_smoother.py``).
"""

from __future__ import annotations

from vision.filters.kalman import KalmanSmoother
from vision.filters.one_euro import OneEuroSmoother

SMOOTHERS: dict[str, type] = {"kalman": KalmanSmoother, "one-euro": OneEuroSmoother}


def register_smoother(name: str, cls: type) -> None:
    """Make ``cls`` available as ``SmootherSettings(kind=name)``."""
    if not (isinstance(name, str) and name):
        raise ValueError("a smoother's name is a non-empty string")
    SMOOTHERS[name] = cls
