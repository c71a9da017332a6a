"""Example 4: a new smoother in the filter slot — registered by name, used by a preset, run in the loop.

A smoother is a class with ``__init__(settings, p0)`` and ``update(z) -> estimate`` (mm); this one is an
exponential moving average whose weight comes from the settings' ``beta``. The thesis's start gate, outlier
gate, step limiter, initialisation and workspace check stay around it (`vision.filters.SmoothedFilter`).

    uv run python examples/04_new_smoother.py
"""

from __future__ import annotations

import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from twin.experiment.loop import run
from twin.experiment.scenario import VisionSettings, scenario
from vision.filters import SmootherSettings, register_smoother
from vision.presets import PRESETS


class ExponentialSmoother:
    """x <- x + a (z - x), a = clip(beta * 20, 0.05, 1)."""

    def __init__(self, settings: SmootherSettings, p0: np.ndarray):
        self.a = float(np.clip(settings.beta * 20.0, 0.05, 1.0))
        self.x = np.array(p0, dtype=float)

    def update(self, z: np.ndarray) -> np.ndarray:
        self.x = self.x + self.a * (np.asarray(z, dtype=float) - self.x)
        return self.x.copy()


def main() -> None:
    register_smoother("exponential", ExponentialSmoother)
    settings = replace(PRESETS["kalman-absolute"], smoother=SmootherSettings("exponential", beta=0.025))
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
