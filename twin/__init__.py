"""Twin room: the MuJoCo world, the cameras, the operator, the loop, metrics, recordings and the command line.

MuJoCo and PyOpenGL choose their GL platform when first imported, so the offscreen default (EGL, which
needs no display) is set here, before any submodule imports them. A user's own MUJOCO_GL or
PYOPENGL_PLATFORM is kept.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
