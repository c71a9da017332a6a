"""The one-way doors between the rooms (DESIGN.md): checked in fresh interpreters."""

import subprocess
import sys

import pytest


def _loaded(module: str) -> set[str]:
    code = f"import sys, {module}; print(' '.join(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    return set(out.split())


@pytest.mark.parametrize(
    "module, forbidden",
    [
        ("controller", {"mujoco", "cv2", "twin"}),
        ("controller.kinematics", {"mujoco", "cv2", "twin"}),
        ("controller.rapid", {"mujoco", "cv2", "twin"}),
        ("controller.irc5", {"mujoco", "cv2", "twin"}),
        ("controller.programs", {"mujoco", "cv2", "twin"}),
        ("controller.transport", {"mujoco", "cv2", "twin"}),
        ("vision", {"mujoco", "twin"}),
        ("vision.pipeline", {"mujoco", "twin", "pinocchio"}),
        ("vision.sources", {"mujoco", "twin"}),
    ],
)
def test_imports_keep_the_doors(module, forbidden):
    loaded = _loaded(module)
    assert not (loaded & forbidden), f"importing {module} loads {sorted(loaded & forbidden)}"


def test_doors_test_can_fail():
    """The probe sees a module that is loaded: importing twin.scene does load mujoco."""
    assert "mujoco" in _loaded("twin.scene")
