"""Example 4: a new smoother in the filter slot — registered by name, used by a preset, run in the loop.

A smoother is a class with ``__init__(settings, p0)`` and ``update(z) -> estimate`` (mm) and a frozen dataclass
of its own settings (a `SmootherSettings` subclass whose ``kind`` is its name); this one is an exponential moving
average with its weight ``alpha``. Registered, it is also what a preset file's ``[smoother] kind = "exponential"``
reads. The thesis's start gate, outlier gate, step limiter, initialisation and workspace check stay around it
(`vision.filters.SmoothedFilter`).

    uv run python examples/04_new_smoother.py
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import ClassVar

import numpy as np

from twin.experiment.loop import run
from twin.experiment.scenario import VisionSettings, scenario
from vision.filters import SmootherSettings, register_smoother
from vision.presets import PRESETS


@dataclass(frozen=True)
class ExponentialSettings(SmootherSettings):
    kind: ClassVar[str] = "exponential"
    alpha: float = 0.5

    def __post_init__(self):
        super().__post_init__()
        if not 0 < self.alpha <= 1:
            raise ValueError(f"alpha must be in (0, 1], got {self.alpha!r}")


class ExponentialSmoother:
    """x <- x + alpha (z - x)."""

    def __init__(self, settings: ExponentialSettings, p0: np.ndarray):
        self.a = settings.alpha
        self.x = np.array(p0, dtype=float)

    def update(self, z: np.ndarray) -> np.ndarray:
        self.x = self.x + self.a * (np.asarray(z, dtype=float) - self.x)
        return self.x.copy()


def main() -> None:
    register_smoother("exponential", ExponentialSmoother, ExponentialSettings)
    settings = replace(PRESETS["kalman-absolute"], smoother=ExponentialSettings(alpha=0.5))
    sc = scenario("figure-eight")
    sc = sc.with_(duration_s=5.0, vision=VisionSettings(settings, "truth"),
                  scene=replace(sc.scene, optics=sc.scene.optics.at_width(320)))
    with tempfile.TemporaryDirectory() as tmp:
        m = run(sc, Path(tmp), record=False, make_plots=False)
    tr = m["tracking_mm"] or {}
    print(f"exponential smoother: {m['frames']['sent']} frames, tracking RMS {tr.get('rms', float('nan')):.1f} mm, "
          f"states {m['vision']['states']}")


if __name__ == "__main__":
    main()
