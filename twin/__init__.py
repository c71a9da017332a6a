"""Twin room: the station, the MuJoCo world, experiments (scenarios, the closed loop, metrics, recordings),
studies and the command line.

MuJoCo and PyOpenGL choose their GL platform when first imported, so the offscreen default (EGL, which
needs no display) is set here, before any submodule imports them. A user's own MUJOCO_GL or
PYOPENGL_PLATFORM is kept.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

from twin.errors import ConfigError, RenderError, TwinError  # noqa: E402

#: What a user imports, by the module that defines it (imported on first use: the station stays MuJoCo-free).
_EXPORTS = {
    "Scenario": "twin.experiment.scenario",
    "scenario": "twin.experiment.scenario",
    "load_toml": "twin.experiment.scenario",
    "save_toml": "twin.experiment.scenario",
    "run": "twin.experiment.loop",
    "simulate": "twin.experiment.loop",
    "SceneConfig": "twin.station.config",
    "Scene": "twin.world.scene",
    "C270Rig": "twin.world.cameras",
    "World": "twin.world.physics",
}

__all__ = sorted([*['ConfigError', 'RenderError', 'TwinError'], *_EXPORTS])


def __getattr__(name: str):
    """The public API, imported on first use (so that ``import twin.<room>`` loads only that room)."""
    import importlib

    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
