"""Twin room: the station, the MuJoCo world, experiments (scenarios, the closed loop, metrics, recordings),
studies and the command line.

MuJoCo and PyOpenGL choose their GL platform when first imported, so the offscreen default (EGL, which
needs no display) is set here, before any submodule imports them. A user's own MUJOCO_GL or
PYOPENGL_PLATFORM is kept.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import lazy_loader  # noqa: E402

from twin.errors import ConfigError, RenderError, TwinError  # noqa: E402

#: What a user imports, by the module that defines it, imported on first use (lazy-loader: so that
#: ``import twin.<room>`` loads only that room)
__getattr__, __dir__, _lazy_all = lazy_loader.attach(
    __name__,
    submod_attrs={
        "experiment.scenario": ["Scenario", "scenario", "load_toml", "save_toml"],
        "experiment.loop": ["run", "simulate"],
        "station.config": ["SceneConfig"],
        "world.scene": ["Scene"],
        "world.cameras": ["C270Rig"],
        "world.physics": ["World"],
    },
)
__all__ = sorted([*['ConfigError', 'RenderError', 'TwinError'], *_lazy_all])
